"""``python -m sb3_prmorl``: the command line."""

import sys

from sb3_prmorl.cli import main

sys.exit(main())
