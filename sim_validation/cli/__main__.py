"""`python -m sim_validation.cli`: the same entry point as the `cruise-dash` console script."""
import sys

from sim_validation.cli import main

sys.exit(main())
