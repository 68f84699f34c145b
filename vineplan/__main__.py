"""Entry point for ``python -m vineplan``."""
import sys

from vineplan.cli import main

sys.exit(main())
