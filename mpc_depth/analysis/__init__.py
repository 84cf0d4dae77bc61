"""Pure functions on what the loop produced or on the controller's matrices:

- `metrics`: energy, reduction, errors over windows, settling, saturation, solve time;
- `stability`: eq. 26 and the full closed-loop spectral radius over α × β;
- `pareto`: per-cell summaries, the Pareto front and its knee.

May import: `loop`, `control`, `vehicle`, `config`, `kernel`, `errors`. Writes no file.
"""
