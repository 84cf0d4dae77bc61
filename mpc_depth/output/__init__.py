"""Files: how every result is written and read back.

- `results`: CSV and JSON codecs, atomic writes, run folders and their locks, provenance;
- `columns`: every output column with its unit and meaning (docs/outputs.md is made from it);
- `shipped`: the configs shipped as package data, and `mpc-depth init`.

May import: `config`, `errors`. Knows nothing of how the numbers were computed.
"""
