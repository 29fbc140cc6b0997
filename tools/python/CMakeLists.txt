# The `mmism` Python package: the pybind11 extension _mmism plus the pure-Python files, laid out
# in ${CMAKE_BINARY_DIR}/python/mmism so that PYTHONPATH=build/python imports it, and installed
# into ${MMISM_PYTHON_INSTALL_DIR} (a site-packages folder under the prefix).
# NO_EXTRAS: no LTO of the glue (the kernels are in the static core libraries anyway).
pybind11_add_module(_mmism NO_EXTRAS src/module.cpp src/errors.cpp src/arrays.cpp src/frame.cpp
  src/model.cpp src/point_ops.cpp src/train_ops.cpp src/photometric_error.cpp)
# The fused photometric error rounds as torch's composition of element-wise ops does: no FMA.
set_source_files_properties(src/photometric_error.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
target_link_libraries(_mmism PRIVATE mmism mmism_io mmism_internal)
target_include_directories(_mmism PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
set(MMISM_PYTHON_PACKAGE_DIR ${CMAKE_BINARY_DIR}/python/mmism)
set_target_properties(_mmism PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${MMISM_PYTHON_PACKAGE_DIR})

file(GLOB MMISM_PYTHON_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mmism/*.py)
foreach(f ${MMISM_PYTHON_FILES})
  get_filename_component(name ${f} NAME)
  configure_file(${f} ${MMISM_PYTHON_PACKAGE_DIR}/${name} COPYONLY)
endforeach()

set(MMISM_PYTHON_INSTALL_DIR
    ${CMAKE_INSTALL_LIBDIR}/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages
    CACHE STRING "Where `cmake --install` puts the mmism Python package (relative to the prefix)")
install(TARGETS _mmism LIBRARY DESTINATION ${MMISM_PYTHON_INSTALL_DIR}/mmism)
install(FILES ${MMISM_PYTHON_FILES} DESTINATION ${MMISM_PYTHON_INSTALL_DIR}/mmism)
