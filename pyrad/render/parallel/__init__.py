"""rpict's worker processes: the one place pyrad knows of processes.

The integrator and the ambient engine know nothing of processes. Work that may go elsewhere is
cut into numbered chunks with random streams of their own (pyrad.render.chunks), so the
picture never depends on how many processes render it; this package decides whether a picture
gets workers and hands them the chunks:

  farm.py      LocalFarm (the chunks done here) and ProcessFarm (forked workers), both
               Executors (pyrad.render.chunks) and pixel samplers; when a picture gets
               workers (start_farm); PYRAD_PROCESSES
  tasks.py     what a worker does with a task: a chunk of pixel samples, or a chunk of new
               ambient records' hemispheres (pyrad.render.ambient.new_records)
  deferred.py  with -ab 1 and a cache: pixels traced without their ambient light, which the
               cache's process adds
"""
