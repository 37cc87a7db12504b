"""
Offline analysis: the paper's published values, their reproduction, plots, CLI commands.

``paper`` (Tables 1-8 and the numbers of the text, with their source), ``reproduce`` (every
cell computed by us beside the paper's), ``plots`` (matplotlib is imported only here),
``commands`` (the ``ved-bridge`` subcommands).
"""
