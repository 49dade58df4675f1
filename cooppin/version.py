"""The package's version, in the bottom layer so that every layer can name it (``cooppin.__version__``)."""

__version__ = "0.2.0"
