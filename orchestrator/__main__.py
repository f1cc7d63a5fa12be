"""``python -m orchestrator``: see :mod:`orchestrator.cli`."""
import signal
import sys

try:
    from .cli import main
    code = main()
except KeyboardInterrupt:          # Ctrl-C before main() took over the signals
    print("interrupted (SIGINT); nothing was written", file=sys.stderr)
    code = 130
# the process ends now: no signal may cut the exit handlers short (they remove the temporary
# FMU folders, orchestrator.master._cleanup)
for _s in (signal.SIGINT, signal.SIGTERM):
    signal.signal(_s, signal.SIG_IGN)
sys.exit(code)
