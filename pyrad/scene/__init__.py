"""The scene language: reading .rad files into Primitive records (see primitive.py)."""
from pyrad.scene.primitive import Primitive
from pyrad.scene.reader import read_scene_file, read_scene_files, read_scene_text

__all__ = ["Primitive", "read_scene_file", "read_scene_files", "read_scene_text"]
