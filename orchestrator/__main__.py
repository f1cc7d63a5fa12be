"""``python -m orchestrator``: see :mod:`orchestrator.cli`."""
import signal
import sys

try:
    from .cli import main
    # the command line process: plots may be drawn by renderer processes beside the simulation
    code = main(background_plots=True)
except KeyboardInterrupt:          # Ctrl-C before main() took over the signals
    print("interrupted (SIGINT); nothing was written", file=sys.stderr)
    code = 130
except ImportError as e:           # ... while a C extension was being imported (numpy)
    cause = e
    while cause is not None and not isinstance(cause, KeyboardInterrupt):
        cause = cause.__cause__ or cause.__context__
    if cause is None:
        raise
    print("interrupted (SIGINT); nothing was written", file=sys.stderr)
    code = 130
# the process ends now: no signal may cut the exit handlers short (they remove the temporary
# FMU folders, orchestrator.master._cleanup)
for _s in (signal.SIGINT, signal.SIGTERM):
    signal.signal(_s, signal.SIG_IGN)
sys.exit(code)
