"""Light probes: their mappings and sequences of them captured along a path.

  mappings.py  the three probe layouts (mirror ball, angular map, latitude-longitude): pure,
               vectorized functions between world directions and picture coordinates
  resample.py  a probe picture redrawn from one layout into another (pyrad probemap)
  sequence.py  the sequence file (one probe a line, ``x y z picture``) and its probes
  path.py      which probes light a point: nearest point of the path, ray projection onto
               it (Khoury 2009 eq. 3.3, generalised to a polyline), mirror-sphere
               reprojection (eq. 3.4)
"""
