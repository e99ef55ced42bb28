"""``python -m cosim.cli``: the ``tvc-cosim`` command."""

import sys

from cosim.cli import main

sys.exit(main())
