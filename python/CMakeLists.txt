# The Python module (docs/python.md): _ffr (pybind11) and the package ffr around it, laid out in
# ${CMAKE_BINARY_DIR}/python/ffr so that PYTHONPATH=build/python makes `import ffr` work.
pybind11_add_module(_ffr MODULE ffr_module.cpp)
target_link_libraries(_ffr PRIVATE ffr_lib ffr_warnings)
set_target_properties(_ffr PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/ffr)
# The package's Python code, copied whenever it changes.
set(FFR_PY_INIT ${CMAKE_BINARY_DIR}/python/ffr/__init__.py)
add_custom_command(OUTPUT ${FFR_PY_INIT}
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/ffr/__init__.py ${FFR_PY_INIT}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ffr/__init__.py)
add_custom_target(ffr_python_package ALL DEPENDS ${FFR_PY_INIT})
add_dependencies(_ffr ffr_python_package)
