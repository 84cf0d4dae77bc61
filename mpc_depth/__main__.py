"""`python -m mpc_depth`: the same command line as `mpc-depth`."""

from mpc_depth.cli import main

if __name__ == "__main__":
    main()
