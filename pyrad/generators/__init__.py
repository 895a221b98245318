"""Scene generators (genbox, genworm, xform, gensky) as pure functions returning primitives."""
