# The ranks of a data-parallel training run: MPI when CASG_MPI=ON (Open MPI from Debian:
# libopenmpi-dev), else one process.
if(CASG_MPI)
  add_library(casg_dist STATIC ranks.cpp ranks_mpi.cpp)
  target_link_libraries(casg_dist PRIVATE MPI::MPI_CXX)
else()
  add_library(casg_dist STATIC ranks.cpp ranks_single.cpp)
endif()
target_include_directories(casg_dist PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
