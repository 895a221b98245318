"""Materials: each module implements a family of Radiance's material types.

  light.py       light, glow, spotlight, illum   (Radiance's m_light in source.c)
  normal.py      plastic, metal                  (normal.c)
  dielectric.py  dielectric, interface, glass    (dielectric.c, glass.c)

A module declares the types it renders with ``@implements(...)`` (pyrad.scene.types) on a
factory(record, ctx) -> model whose ``shade(ctx, shading)`` answers a group of hits
(pyrad.render.context); pyrad.render.plugins finds the module. The integrator groups the hits
of a ray batch by modifier chain, applies its patterns and textures to the Shading, then calls
the material's ``shade``. Models are made once per modifier record, so per-record work
(argument checks, .cal compilation, picture loading) happens before any ray is shaded.
"""
