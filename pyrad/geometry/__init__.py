"""Geometry of the scene's surfaces: polygon triangulation now; intersection code for the
renderer (Embree triangles, exact spheres, cones and rings) will live beside it."""
