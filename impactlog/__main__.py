"""``python -m impactlog`` runs the command line."""

from impactlog.cli import main

raise SystemExit(main())
