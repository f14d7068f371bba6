"""Sub-commands of ``drake-masonry``: one module each, discovered by :mod:`drake_masonry.cli`.

A module here must define ``register(subparsers)`` that adds a parser and sets
``parser.set_defaults(func=run)`` where ``run(args) -> int`` returns the exit code and raises
:class:`drake_masonry.spec.errors.InputError` for bad input.
"""
