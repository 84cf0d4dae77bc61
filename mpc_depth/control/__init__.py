"""The controller: the paper's velocity-form MPC with the energy term.

- `prediction`: S_u, S_x, I_c, I_Δ (eqs. 6, 15-17);
- `qp`: H once (eq. 20), q and bounds per step (eq. 21), the closed-form gain (eq. 22), KKT residuals;
- `cost`: the electrical cost: its power-cone form, J evaluated directly, the active-set polish;
- `solvers/`: closed, osqp, clarabel, daqp, scs and qpsolvers:NAME behind one interface;
- `estimator`: the steady-state Kalman filter of `state: kalman`;
- `controller`: EnergyMPC, u(k) per step with clipping and the failure policy.

May import: `vehicle`, `config`, `kernel`, `errors`.
"""
