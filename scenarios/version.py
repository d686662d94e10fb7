"""The one version of the toolkit: every stamp (run metadata, reproductions, datasets) and the
package metadata (``pyproject.toml`` reads it) come from here."""

__version__ = "0.1.0"


def code_version() -> str:
    """The toolkit's version, as stamped into the files it writes."""
    return __version__
