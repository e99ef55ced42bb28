"""Build tooling, host side only: the FMUs and the C vendor motor, the shipped systems, the build
manifest, and the isolated interpreter the FMU tests run in.

Modules
-------
sources       where the shipped packages and the FMU sources are
manifest      hashes of what defines each artifact; stale-build detection
fmu_build     build the pythonfmu FMUs, everything (``build_all``), or only what is stale
vendor_build  the C vendor motor FMU with gcc (or fmpy's CMake route)
systems       the paper system and its vendor-motor variant, as SSP
isolated      run code in a fresh interpreter that has not imported cosim
"""
