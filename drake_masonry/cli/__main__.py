"""``python -m drake_masonry.cli``: the same as the ``drake-masonry`` console script."""

from drake_masonry.cli.main import entry

entry()
