"""The closed loop, driven two ways over the same pieces (the kernel's plant step, first-move law,
clipping, box-QP step and runaway check):

- `simulate`: one run, one sample at a time, any back-end -> `Trajectory` (and the adapters from a
  `Scenario` to the loop's inputs);
- `batch`: many closed loops at once, closed form or exact box QP, through the kernel's compiled
  block loop (numba), or its numpy lockstep.

May import: `control`, `vehicle`, `config`, `kernel`, `errors`.
"""
