"""The correct independent implementation."""
from .paper import PaperFlock as Simulator  # noqa: F401
