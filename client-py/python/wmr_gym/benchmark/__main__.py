"""``python -m wmr_gym.benchmark``: see :mod:`wmr_gym.benchmark.cli`."""

import sys

from .cli import main

sys.exit(main())
