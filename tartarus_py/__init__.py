"""tartarus-py: distributed embodied evolution of robot swarms (DESIGN.md §1)."""

__version__ = "0.1.0"
__all__ = ["__version__"]
