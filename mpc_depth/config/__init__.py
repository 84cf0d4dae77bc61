"""Scenario and sweep files: the schema, the safe YAML reader, `--set` overrides and the error messages
(`mpc_depth.scenario` is the public face)."""
