"""``python -m twin`` = ``aero2-twin``."""

import sys

from twin.apps.cli import main

sys.exit(main())
