"""``python -m drake_masonry.cli``: the same as the ``drake-masonry`` console script."""

import sys

from drake_masonry.cli.main import main

sys.exit(main())
