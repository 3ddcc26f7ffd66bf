# `cmake --install BUILD --prefix P` (docs/install.md): the ffr and ffr-run programs, the static
# libraries, the headers under include/ffr, the CMake package (find_package(ffr CONFIG): the
# targets ffr::runtime, ffr::design and ffr::ffr, the ffr tool's whole set) and the pkg-config
# files ffr-runtime.pc, ffr-design.pc and ffr.pc. Included by the top CMakeLists.txt after lib/
# and tools/. The libraries are found from the umbrella targets' link interfaces, so a library
# added in lib/CMakeLists.txt is installed without a change here; a new external dependency
# stops the configure until it has a pkg-config mapping below and a find_dependency in
# cmake/ffrConfig.cmake.in.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# _ffr_visit(target prefix): depth first over the link interface. Appends to the global
# properties <prefix>_LIBS our static libraries, each after every library it links (reverse it
# for a link line), and to <prefix>_EXTERNAL the imported targets and plain libraries.
function(_ffr_visit target prefix)
  get_property(seen GLOBAL PROPERTY ${prefix}_SEEN)
  if(target IN_LIST seen)
    return()
  endif()
  set_property(GLOBAL APPEND PROPERTY ${prefix}_SEEN ${target})
  get_target_property(deps ${target} INTERFACE_LINK_LIBRARIES)
  foreach(dep IN LISTS deps)
    # $<LINK_ONLY:x> (a static library's private link) and $<BUILD_INTERFACE:x> (the tree only).
    string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" dep "${dep}")
    if(dep MATCHES "^\\$<BUILD_INTERFACE:" OR dep STREQUAL "deps-NOTFOUND")
      continue()
    endif()
    if(TARGET ${dep})
      get_target_property(imported ${dep} IMPORTED)
      if(NOT imported)
        _ffr_visit(${dep} ${prefix})
        continue()
      endif()
    endif()
    set_property(GLOBAL APPEND PROPERTY ${prefix}_EXTERNAL ${dep})
  endforeach()
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "STATIC_LIBRARY")
    set_property(GLOBAL APPEND PROPERTY ${prefix}_LIBS ${target})
  endif()
endfunction()

# _ffr_pc_external(dep requires_var libs_var): what one external dependency adds to a
# pkg-config file (Requires of a Debian .pc file, or -l flags where Debian ships none).
function(_ffr_pc_external dep requires_var libs_var)
  set(requires ${${requires_var}})
  set(libs ${${libs_var}})
  if(dep STREQUAL "Eigen3::Eigen")
    list(APPEND requires eigen3)
  elseif(dep STREQUAL "nlohmann_json::nlohmann_json")
    list(APPEND requires nlohmann_json)
  elseif(dep MATCHES "^SUNDIALS::(.+)_shared$")  # libsundials-dev ships no .pc files
    list(APPEND libs -lsundials_${CMAKE_MATCH_1})
  elseif(dep STREQUAL "Threads::Threads")
    list(APPEND libs -pthread)
  elseif(dep STREQUAL "PkgConfig::NLOPT")
    list(APPEND requires nlopt)
  elseif(dep STREQUAL "PkgConfig::IPOPT")
    list(APPEND requires ipopt)
  elseif(dep STREQUAL "PkgConfig::CRYPTO")
    list(APPEND requires libcrypto)
  elseif(dep STREQUAL "PkgConfig::MATIO")  # ffr export (libmatio-dev)
    list(APPEND requires matio)
  elseif(dep STREQUAL "SLICOT::SLICOT")  # cmake/FindSLICOT.cmake: SLICOT and LAPACK/BLAS
    list(APPEND libs -lslicot)
    list(APPEND requires lapack blas)
  else()
    message(FATAL_ERROR "cmake/install.cmake: the libraries link ${dep}, which has no pkg-config "
                        "mapping in _ffr_pc_external (and may need a find_dependency in "
                        "cmake/ffrConfig.cmake.in)")
  endif()
  set(${requires_var} ${requires} PARENT_SCOPE)
  set(${libs_var} ${libs} PARENT_SCOPE)
endfunction()

# The umbrellas, each installed under its own name (ffr::runtime, ffr::design, ffr::ffr) with
# its pkg-config file. Each pkg-config file lists the libraries the ones before it do not have
# and Requires the one before it, so that its libraries come first on the link line.
set(_ffr_umbrellas ffr_runtime runtime ffr-runtime "the run-time libraries: artifacts, closed loop, simulation"
                   ffr_design design ffr-design "the design libraries: primary, reduction, observer, MPC design, LTI"
                   ffr_lib ffr ffr "every library the ffr tool links (also the grid-code assessment)")
set(_ffr_installed_libs)
set(_ffr_mapped_external)
set(_ffr_previous_pc)
# The .pc files find the prefix from their own folder (relocatable).
file(RELATIVE_PATH FFR_PC_PREFIX /root/${CMAKE_INSTALL_LIBDIR}/pkgconfig /root)
string(REGEX REPLACE "/$" "" FFR_PC_PREFIX "${FFR_PC_PREFIX}")
while(_ffr_umbrellas)
  list(POP_FRONT _ffr_umbrellas umbrella export_name pc_name pc_description)
  _ffr_visit(${umbrella} _FFR_${export_name})
  get_property(libs GLOBAL PROPERTY _FFR_${export_name}_LIBS)
  get_property(external GLOBAL PROPERTY _FFR_${export_name}_EXTERNAL)
  list(REVERSE libs)
  set(pc_libs)
  foreach(lib IN LISTS libs)
    if(NOT lib IN_LIST _ffr_installed_libs)
      list(APPEND pc_libs -l${lib})
    endif()
  endforeach()
  list(APPEND _ffr_installed_libs ${libs})
  list(REMOVE_DUPLICATES _ffr_installed_libs)
  set(pc_requires ${_ffr_previous_pc})
  list(REMOVE_DUPLICATES external)
  foreach(dep IN LISTS external)
    if(NOT dep IN_LIST _ffr_mapped_external)  # else the required file has it
      _ffr_pc_external(${dep} pc_requires pc_libs)
      list(APPEND _ffr_mapped_external ${dep})
    endif()
  endforeach()
  list(REMOVE_DUPLICATES pc_requires)
  list(REMOVE_DUPLICATES pc_libs)
  list(JOIN pc_requires " " FFR_PC_REQUIRES)
  list(JOIN pc_libs " " FFR_PC_LIBS)
  set(FFR_PC_NAME ${pc_name})
  set(FFR_PC_DESCRIPTION ${pc_description})
  configure_file(${PROJECT_SOURCE_DIR}/cmake/ffr.pc.in ${CMAKE_BINARY_DIR}/pkgconfig/${pc_name}.pc @ONLY)
  set_target_properties(${umbrella} PROPERTIES EXPORT_NAME ${export_name})
  set(_ffr_previous_pc ${pc_name})
endwhile()
# The libraries are ffr::io, ffr::closedloop, ... in the package (the umbrellas link them).
foreach(lib IN LISTS _ffr_installed_libs)
  string(REGEX REPLACE "^ffr_" "" name ${lib})
  set_target_properties(${lib} PROPERTIES EXPORT_NAME ${name})
endforeach()

install(TARGETS ffr ffr-run RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS ${_ffr_installed_libs} ffr_runtime ffr_design ffr_lib EXPORT ffrTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
# Every header of lib/ but the private SLICOT declarations, in its folder; and the version.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/lib/ DESTINATION include/ffr
        FILES_MATCHING PATTERN "*.hpp" PATTERN "*_internal.hpp" EXCLUDE)
install(FILES ${CMAKE_BINARY_DIR}/generated/ffr/version.hpp DESTINATION include/ffr)

set(_ffr_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/ffr)
install(EXPORT ffrTargets NAMESPACE ffr:: DESTINATION ${_ffr_cmake_dir})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/ffrConfig.cmake.in
                              ${CMAKE_BINARY_DIR}/cmake/ffrConfig.cmake
                              INSTALL_DESTINATION ${_ffr_cmake_dir})
# 0.x: a minor version may change the interfaces.
write_basic_package_version_file(${CMAKE_BINARY_DIR}/cmake/ffrConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/cmake/ffrConfig.cmake ${CMAKE_BINARY_DIR}/cmake/ffrConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/cmake/FindSLICOT.cmake
        DESTINATION ${_ffr_cmake_dir})
install(FILES ${CMAKE_BINARY_DIR}/pkgconfig/ffr-runtime.pc ${CMAKE_BINARY_DIR}/pkgconfig/ffr-design.pc
              ${CMAKE_BINARY_DIR}/pkgconfig/ffr.pc
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
