"""Running the command line inside a test: ``rc, out, err = run(argv, capsys)``."""

from __future__ import annotations

from cranksynth import cli


def run(argv, capsys):
    """(exit code, stdout, stderr) of ``cranksynth argv``; argparse exits become codes."""
    try:
        rc = cli.main([str(a) for a in argv])
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err
