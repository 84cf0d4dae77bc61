"""What a command computes, as data: a scenario's variants, checks, comparisons and many runs.

- `experiment`: a scenario's variants -> trajectories and metrics rows;
- `check`: the one full check every command runs first (back-ends set up, size estimated);
- `compare`: back-ends in shadow mode and in their own loops;
- `sweep/`: a grid × seeds, run in parallel and resumable (definition, tasks, executors, files, run);
- `tune`: the least-energy β (and α) within an error budget;
- `frontier`: the energy–error fronts of α, β, α × β and the electrical cost;
- `reproduce`: the paper's Tables 3-7 over seeds.

May import: `output`, `analysis`, `loop`, `control`, `vehicle`, `config`, `kernel`, `errors`; never
`plots`, `api` or `cli` (a study returns data; the API draws and prints).
"""
