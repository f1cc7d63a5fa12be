"""``python -m orchestrator``: see :mod:`orchestrator.cli`."""
import sys

from .cli import main

# the command line process: plots may be drawn by renderer processes beside the simulation
sys.exit(main(background_plots=True))
