"""The scene language: reading .rad files into Primitive records (see primitive.py)."""
from pyrad.scene.primitive import Primitive

__all__ = ["Primitive"]
