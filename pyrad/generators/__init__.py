"""Scene generators as pure functions: arguments in, primitives out (genbox, genworm, xform)."""
