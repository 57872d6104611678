"""``cnnav`` and ``python -m cnnav``: SIGINT and SIGTERM are a Ctrl-C from the first instruction
(:func:`cnnav.signals.stop_signals`, taken before the command line's modules are imported and
its click command is built, ~0.5 s of a fresh process) to the last; then the command line
(:func:`cnnav.cli.main`). A signal that lands outside a command (while the modules load, or
between click's steps, where click would say "Aborted!" and exit 1) ends it as one: exit 128
+ the signal."""

from __future__ import annotations

import signal
import sys


def main() -> None:
    from cnnav.signals import signum_of, stop_signals

    with stop_signals() as got:
        try:
            from cnnav.cli import main as cli

            cli()
        except KeyboardInterrupt as exc:  # before or after the command itself
            sys.stderr.write(f"interrupted ({signal.Signals(signum_of(exc)).name})\n")
            sys.exit(128 + signum_of(exc))
        except SystemExit as exc:
            if got["signal"] is not None and exc.code == 1:  # click's Abort of a signal
                sys.exit(128 + got["signal"])
            raise


if __name__ == "__main__":
    main()
