"""``python -m liepc_guidance.tools.tuner``: same as ``liepc-tune``."""

import sys

from liepc_guidance.tools.tuner.cli import main

sys.exit(main())
