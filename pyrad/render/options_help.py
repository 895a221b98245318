"""The -help text of the view and render options rpict, rtrace and rview share.

One place for the one-line meanings (paraphrasing Radiance 6's rpict(1) and rtrace(1)), so the
three commands' -help cannot drift apart. Defaults differ between rpict and rtrace: each
prints its own with -defaults.
"""

VIEW_OPTIONS_HELP = """\
view options:
  -vt[vlhacs]   view type: v perspective, l parallel, h hemispherical, a angular fisheye,
                c cylindrical panorama, s planisphere (stereographic)
  -vp x y z     view point          -vd x y z  view direction    -vu x y z  view up vector
  -vh deg       horizontal size (degrees; world units for -vtl)   -vv deg  vertical size
  -vo dist      fore clipping distance     -va dist  aft clipping distance (0: none)
  -vs f         view shift (image offset, in image widths)   -vl f  view lift (heights)
  -vf file      read view options from a view file or a picture's VIEW= header line
"""

RENDER_OPTIONS_HELP = """\
render options ([+-] booleans toggle without a sign):
  -i[+-]        irradiance instead of radiance at the surfaces seen
  -u[+-]        uncorrelated random sampling (on: a fresh seed each run; off: repeatable)
  -bv[+-]       back faces visible (off: rays pass through the back of surfaces)
  -dt frac      direct threshold: stop shadow testing below this fraction of the value
  -dc frac      direct certainty of the shadow test cut-off
  -dj frac      direct jitter: sample light sources over their area (0: fixed points)
  -ds frac      direct sampling: subdivide sources larger than this ratio of size to distance
  -dr N         relays for virtual light sources (mirrors, prisms)
  -dp D         virtual source presampling density (points per steradian)
  -dv[+-]       light sources visible to view rays
  -ss samp      specular sampling of rough highlights (0: none; -sj is the old name)
  -st frac      specular threshold below which highlights are not sampled
  -lr N         limit reflections to N (N <= 0: Russian roulette down to -lw)
  -lw frac      limit ray weight: rays worth less than frac are not traced
  -av r g b     ambient value: the indirect radiance where -ab bounces end
  -aw N         weight of -av in the average of computed ambient values (0: none)
  -ab N         ambient bounces (0: no indirect calculation beyond -av)
  -aa acc       ambient accuracy (0: no interpolation between ambient values)
  -ar res       ambient resolution: the finest spacing is scene size / res
  -ad N         ambient divisions: hemisphere samples per ambient value
  -as N         ambient super-samples in the directions of most change
  -af file      ambient file: keep ambient values between runs
  -ae mod       exclude surfaces with modifier mod from the ambient calculation;
                -aE file reads the modifiers from file
  -ai mod       include only surfaces with modifier mod; -aI file reads them from file
  -ma r g b, -mg gecc, -ms dist  medium albedo, eccentricity, sampling distance: accepted,
                without a medium (-me 0 0 0, no mist) they change nothing
  --diffuse-preview sh|voronoi  pyrad only, with -ab 1 or more: the ambient light of diffuse
                surfaces is the irradiance of a probeseq environment's precomputed diffuse
                data (spherical harmonics or Voronoi down-sampling) at the nearest path
                point; fast, and nothing in the scene occludes or reflects it (README)
"""

RENDER_NOT_SUPPORTED = """\
-f source (.cal file), -e name=expr (.cal definitions), -cs N (spectral sampling),
-cw nmA nmB (wavelength range), -me r g b (a participating medium, when non-zero), -ap file (photon maps), -am frac, -ac pagesize, -aC cachesize (photon caches),
-features (list features), $EVAR (options from an environment variable)"""
