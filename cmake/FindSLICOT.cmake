# FindSLICOT: the SLICOT library (Debian libslicot-dev) and the LAPACK/BLAS it needs.
# Defines the imported target SLICOT::SLICOT.
find_package(LAPACK REQUIRED)
find_library(SLICOT_LIBRARY NAMES slicot)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(SLICOT REQUIRED_VARS SLICOT_LIBRARY)
if(SLICOT_FOUND AND NOT TARGET SLICOT::SLICOT)
  add_library(SLICOT::SLICOT UNKNOWN IMPORTED)
  set_target_properties(SLICOT::SLICOT PROPERTIES IMPORTED_LOCATION "${SLICOT_LIBRARY}"
                        INTERFACE_LINK_LIBRARIES "${LAPACK_LIBRARIES}")
endif()
