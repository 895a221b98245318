"""Patterns and textures: modifiers that change a material's colour (pcol) or perturb its
surface normal (pert) before it shades a hit.

One module per family of the scene language:
  func.py     brightfunc, colorfunc, texfunc   (procedural, .cal expressions)
  picture.py  colorpict                         (a Radiance picture, .cal coordinates)
  data.py     brightdata, colordata             (Radiance data files, .cal coordinates)
  calenv.py   the ray variables the .cal functions see (Radiance's func.c)

Each declares its types with ``@implements(...)`` (pyrad.scene.types); pyrad.render.plugins
finds the modules. texdata, mixtures and text patterns are not implemented: oconv refuses
them as "not supported by pyrad's renderer yet" once a surface uses them.
"""
