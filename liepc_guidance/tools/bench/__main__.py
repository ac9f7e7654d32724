"""``python -m liepc_guidance.tools.bench``: same as ``liepc-bench``."""

import sys

from liepc_guidance.tools.bench.cli import main

sys.exit(main())
