# FindFFTW: the double-precision FFTW 3 library and, when present, its MPI
# interface (Debian: libfftw3-dev, libfftw3-mpi-dev). FFTW ships no CMake
# package config, hence this module.
#
# Imported targets:
#   FFTW::fftw3      libfftw3 with fftw3.h
#   FFTW::fftw3_mpi  libfftw3_mpi with fftw3-mpi.h (links FFTW::fftw3 and, if
#                    that target exists, MPI::MPI_C); only if the library is found
#
# Components: `mpi` makes FFTW::fftw3_mpi required (find_package(FFTW
# REQUIRED COMPONENTS mpi)); without it the MPI part is looked for but optional.
# Result variables: FFTW_FOUND, FFTW_mpi_FOUND, FFTW_INCLUDE_DIR, FFTW_LIBRARY,
# FFTW_MPI_INCLUDE_DIR, FFTW_MPI_LIBRARY.
find_path(FFTW_INCLUDE_DIR NAMES fftw3.h)
find_library(FFTW_LIBRARY NAMES fftw3)
find_path(FFTW_MPI_INCLUDE_DIR NAMES fftw3-mpi.h HINTS "${FFTW_INCLUDE_DIR}")
if(FFTW_LIBRARY)
  get_filename_component(_fftw_libdir "${FFTW_LIBRARY}" DIRECTORY)
endif()
find_library(FFTW_MPI_LIBRARY NAMES fftw3_mpi HINTS "${_fftw_libdir}")
unset(_fftw_libdir)

if(FFTW_MPI_INCLUDE_DIR AND FFTW_MPI_LIBRARY)
  set(FFTW_mpi_FOUND TRUE)
else()
  set(FFTW_mpi_FOUND FALSE)
endif()

include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(FFTW REQUIRED_VARS FFTW_LIBRARY FFTW_INCLUDE_DIR HANDLE_COMPONENTS)

if(FFTW_FOUND AND NOT TARGET FFTW::fftw3)
  add_library(FFTW::fftw3 UNKNOWN IMPORTED)
  set_target_properties(FFTW::fftw3 PROPERTIES
    IMPORTED_LOCATION "${FFTW_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${FFTW_INCLUDE_DIR}")
endif()
if(FFTW_FOUND AND FFTW_mpi_FOUND AND NOT TARGET FFTW::fftw3_mpi)
  add_library(FFTW::fftw3_mpi UNKNOWN IMPORTED)
  set(_fftw_mpi_links FFTW::fftw3)
  if(TARGET MPI::MPI_C)
    list(APPEND _fftw_mpi_links MPI::MPI_C)
  endif()
  set_target_properties(FFTW::fftw3_mpi PROPERTIES
    IMPORTED_LOCATION "${FFTW_MPI_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${FFTW_MPI_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES "${_fftw_mpi_links}")
  unset(_fftw_mpi_links)
endif()
mark_as_advanced(FFTW_INCLUDE_DIR FFTW_LIBRARY FFTW_MPI_INCLUDE_DIR FFTW_MPI_LIBRARY)
