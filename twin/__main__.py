"""``python -m twin`` = ``aero2-twin``."""

from twin.apps.cli import entry

entry()
