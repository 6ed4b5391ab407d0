# FindSuiteSparse.cmake -- locate CHOLMOD and UMFPACK (SuiteSparse 5.x).
#
# Debian's libsuitesparse-dev 5.12 ships no CMake package config, so this small
# module finds the headers (in include/suitesparse) and the libraries by name.
#
# Defines the imported targets SuiteSparse::CHOLMOD, SuiteSparse::UMFPACK and
# SuiteSparse::Config, and SuiteSparse_FOUND.

find_path(SuiteSparse_INCLUDE_DIR cholmod.h
  PATH_SUFFIXES suitesparse
  HINTS /usr/include /usr/local/include)

foreach(_lib suitesparseconfig cholmod umfpack amd camd colamd ccolamd)
  string(TOUPPER ${_lib} _up)
  find_library(SuiteSparse_${_up}_LIBRARY NAMES ${_lib})
endforeach()

include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(SuiteSparse
  REQUIRED_VARS SuiteSparse_INCLUDE_DIR SuiteSparse_CHOLMOD_LIBRARY
                SuiteSparse_UMFPACK_LIBRARY SuiteSparse_SUITESPARSECONFIG_LIBRARY)

if(SuiteSparse_FOUND)
  find_package(BLAS REQUIRED)
  find_package(LAPACK REQUIRED)
  if(NOT TARGET SuiteSparse::Config)
    add_library(SuiteSparse::Config UNKNOWN IMPORTED)
    set_target_properties(SuiteSparse::Config PROPERTIES
      IMPORTED_LOCATION "${SuiteSparse_SUITESPARSECONFIG_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${SuiteSparse_INCLUDE_DIR}")
  endif()
  set(_ordering)
  foreach(_o AMD CAMD COLAMD CCOLAMD)
    if(SuiteSparse_${_o}_LIBRARY)
      list(APPEND _ordering "${SuiteSparse_${_o}_LIBRARY}")
    endif()
  endforeach()
  if(NOT TARGET SuiteSparse::CHOLMOD)
    add_library(SuiteSparse::CHOLMOD UNKNOWN IMPORTED)
    set_target_properties(SuiteSparse::CHOLMOD PROPERTIES
      IMPORTED_LOCATION "${SuiteSparse_CHOLMOD_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${SuiteSparse_INCLUDE_DIR}"
      INTERFACE_LINK_LIBRARIES "${_ordering};SuiteSparse::Config;${LAPACK_LIBRARIES};${BLAS_LIBRARIES}")
  endif()
  if(NOT TARGET SuiteSparse::UMFPACK)
    add_library(SuiteSparse::UMFPACK UNKNOWN IMPORTED)
    set_target_properties(SuiteSparse::UMFPACK PROPERTIES
      IMPORTED_LOCATION "${SuiteSparse_UMFPACK_LIBRARY}"
      INTERFACE_INCLUDE_DIRECTORIES "${SuiteSparse_INCLUDE_DIR}"
      INTERFACE_LINK_LIBRARIES "SuiteSparse::CHOLMOD;${_ordering};SuiteSparse::Config;${BLAS_LIBRARIES}")
  endif()
endif()
mark_as_advanced(SuiteSparse_INCLUDE_DIR)
