# scanmesh_sim: the simulated scanner. Figures to scan and the ideal cylindrical sampler.
scanmesh_library(scanmesh_sim
  SOURCES
    src/figure.cpp
    src/head_figure.cpp
    src/marching_tetrahedra.cpp
    src/mesh_loader.cpp
    src/ideal_sampler.cpp
    src/head_lines.cpp
    src/head_sim.cpp
  PUBLIC_DEPS scanmesh_grid scanmesh_protocol
  PRIVATE_DEPS embree fmt::fmt)
