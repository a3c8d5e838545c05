"""``python -m auvpf``: the ``auvpf`` command line (see :mod:`auvpf.cli`)."""

from auvpf.cli import main

raise SystemExit(main())
