"""light probes: mappings, sequences

mappings.py  the three probe layouts (mirror ball, angular map, latitude-longitude): pure,
             vectorized functions between world directions and picture coordinates
resample.py  a probe picture redrawn from one layout into another (pyrad probemap)
"""
