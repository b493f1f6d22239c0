"""``python -m spline_msgs_py.bag recover DIR`` / ``info DIR``."""

import sys

from .cli import main

sys.exit(main())
