"""A bound on the box QP's active-set iterations, and the default cap taken from it.

What is certified, and what is sampled, said apart:

- A worst case in exact arithmetic. kernel.box_qp is a primal active-set method on a strictly
  convex QP: between two minimisers over a working set it adds at most m bounds (a blocked step
  adds one, and a working set holds at most m), and the cost strictly falls from one such minimiser
  to the next, so no working set's minimiser is met twice. With 3^m working sets (each variable free,
  at its lower or at its upper bound) the method ends within (m + 1)·3^m iterations, for any
  parameter (any state, reference and u(k−1)) — barring degenerate zero-length steps. For m = 8
  that is 59,049: a true bound, but no use as a cap.
- A sampling bound over the region the loop visits. The scenario's closed loop is run with
  `seeds` noise streams (the compiled batch, or simulate.run_loop with the kernel's box QP for
  `state: kalman` and a Python plant), each step warm-started as it is in the loop, and the most
  iterations any step used is recorded. It is a sample, not a proof: a state the samples did not
  visit may take more. The default cap is twice that, at least m + 2, and never above
  kernel.qp_max_iter(m); on the cap the C applies its documented fallback and says so in its status.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mpc_depth import kernel as core

DEFAULT_SEEDS = 20  # noise streams of the sampling bound (the batch runs them in well under a second)
PYTHON_SEEDS = 4  # on the one-run path (state: kalman, a Python plant), which is slower
MAX_SEEDS = 10_000  # more is a typo: the loops' records alone would not fit in memory


@dataclass(frozen=True)
class IterationBound:
    """The box QP's iterations: sampled over `runs` closed loops, the worst case, and the cap."""

    plan_size: int  # m
    runs: int  # closed loops sampled
    samples: int  # steps sampled
    sampled_max: int  # the most iterations a sampled step used
    solved_steps: int  # sampled steps that needed the active-set solve (the plan left the box)
    worst_case: int  # (m + 1)·3^m, in exact arithmetic (the module docstring)
    cap: int  # the default cap: 2 × sampled_max, within [m + 2, qp_max_iter(m)]
    path: str  # how the loops ran: batch | one-run

    def text(self) -> str:
        """The bound in a sentence or two, as the export prints it and its README states it."""
        return (
            f"Iteration bound (sampled, not certified): over {self.runs} closed loops of the scenario "
            f"({self.samples:,} steps, {self.solved_steps:,} needing the active-set solve; {self.path} path) the "
            f"box QP used at most {self.sampled_max} iterations; a state outside the sampled region may need "
            f"more. In exact arithmetic the method ends within (m + 1)·3^m = {self.worst_case:,} (m = "
            f"{self.plan_size}). Default cap: {self.cap} (twice the sampled bound, at least m + 2)."
        )


def default_cap(m: int, sampled_max: int) -> int:
    return int(min(core.qp_max_iter(m), max(2 * sampled_max, m + 2)))


def sample_bound(scenario, spec, mpc, seeds: int | None = None) -> IterationBound:
    """The module docstring's sampling bound for the spec's box QP, with the kernel's own cap
    (qp_max_iter) so that the samples are not cut short."""
    from dataclasses import replace

    m = spec.plan_size
    worst = (m + 1) * 3**m
    wide = replace(spec, max_iter=core.qp_max_iter(m))
    settings = scenario.variant(spec.variant)
    from mpc_depth.loop.batch import unsupported_reason

    batch = unsupported_reason(scenario, settings) is None and spec.u_min == -spec.u_max
    count = seeds if seeds is not None else (DEFAULT_SEEDS if batch else PYTHON_SEEDS)
    seed_list = [scenario.seed] + [s for s in range(count) if s != scenario.seed][: max(count - 1, 0)]
    iterations = []
    if batch:
        from mpc_depth.loop.batch import make_case, run_cases

        trajectories = run_cases([make_case(scenario, settings, seed) for seed in seed_list], raise_failures=False)
        iterations = [t.iterations[~np.isnan(t.u)] for t in trajectories]
    else:
        from mpc_depth.export.spec import KernelController
        from mpc_depth.loop.simulate import loop_inputs, run_loop
        from mpc_depth.vehicle.build import plant_from_scenario

        for seed in seed_list:
            inputs = loop_inputs(scenario, spec.state, spec.prediction_horizon, seed)
            t = run_loop(KernelController(wide, mpc), plant_from_scenario(scenario), inputs)  # type: ignore[arg-type]  # EnergyMPC's step interface
            iterations.append(t.iterations[~np.isnan(t.u)])
    every = np.concatenate(iterations) if iterations else np.zeros(0, dtype=int)
    sampled = int(every.max()) if every.size else 0
    return IterationBound(
        plan_size=m,
        runs=len(seed_list),
        samples=int(every.size),
        sampled_max=sampled,
        solved_steps=int(np.count_nonzero(every > 0)),
        worst_case=worst,
        cap=default_cap(m, sampled),
        path="batch" if batch else "one-run",
    )
