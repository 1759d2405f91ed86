"""``python -m twin`` = ``aero2-twin``."""

import sys

from twin.cli import main

sys.exit(main())
