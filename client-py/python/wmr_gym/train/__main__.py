"""``python -m wmr_gym.train``: see :mod:`wmr_gym.train.cli`."""

import sys

from .cli import main

sys.exit(main())
