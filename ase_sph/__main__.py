"""``python -m ase_sph``: the ``ase-sph`` command line."""

import sys

try:
    from .cli import main
except KeyboardInterrupt:
    # Ctrl-C before main() could take over: the same one line and exit code
    # as main's (ase_sph.cli.EXIT_INTERRUPTED, which did not finish importing).
    sys.stderr.write("ase-sph: interrupted\n")
    sys.exit(130)

sys.exit(main())
