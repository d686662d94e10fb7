"""One module per inverse method; each declares its :class:`~inverse.registry.Method` entries in
a module-level ``METHODS`` tuple, which :mod:`inverse.registry` collects (modules whose name
starts with ``_`` hold steps shared by several methods and declare none)."""
