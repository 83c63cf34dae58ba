"""``python -m lightsim.cli``: the same as the ``lightsim`` command."""

import sys

from lightsim.cli import main

__all__: list[str] = []

sys.exit(main())
