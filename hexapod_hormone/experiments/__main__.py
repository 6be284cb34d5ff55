"""``python -m hexapod_hormone.experiments``."""
import sys

from .cli import main

sys.exit(main())
