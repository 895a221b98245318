"""Light probes: their mappings and sequences of them captured along a path.

  sequence.py  the sequence file (one probe a line, ``x y z picture``) and its probes
  path.py      which probes light a point: nearest point of the path, ray projection onto
               it (Khoury 2009 eq. 3.3, generalised to a polyline), mirror-sphere
               reprojection (eq. 3.4)
"""
