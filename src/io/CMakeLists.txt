# Scene readers, writers, synthetic scenes and the visual panel: OpenCV and PCL live only here
# and in the CLI.
# PCL's own CMake config drags in VTK (and MPI on Debian); we need only its PLY I/O,
# so find the headers and the two libraries directly.
find_path(PCL_INCLUDE_DIR pcl/io/ply_io.h PATH_SUFFIXES pcl-1.13 pcl-1.12 pcl-1.14)
find_library(PCL_IO_LIB pcl_io)
find_library(PCL_COMMON_LIB pcl_common)

mmism_folder_library(mmism_io DEPS mmism)
target_link_libraries(mmism_io PRIVATE ${OpenCV_LIBS})
target_include_directories(mmism_io PRIVATE ${OpenCV_INCLUDE_DIRS})
if(PCL_INCLUDE_DIR AND PCL_IO_LIB AND PCL_COMMON_LIB)
  target_include_directories(mmism_io PRIVATE ${PCL_INCLUDE_DIR} ${EIGEN3_INCLUDE_DIR})
  target_link_libraries(mmism_io PRIVATE ${PCL_IO_LIB} ${PCL_COMMON_LIB})
  target_compile_definitions(mmism_io PRIVATE MMISM_HAVE_PCL)
endif()
