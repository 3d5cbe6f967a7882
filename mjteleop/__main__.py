"""``python -m mjteleop`` runs the command line."""

from mjteleop.cli import main

raise SystemExit(main())
