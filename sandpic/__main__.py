"""``python -m sandpic`` runs the command line."""

from sandpic.cli.main import main

raise SystemExit(main())
