# Scene reader and synthetic scenes (src/io/scene*.cpp, src/io/synth.cpp).
mmism_add_gtest(NAME io_scene_reader_test SOURCES scene_reader_test.cpp LIBS mmism_io)
mmism_add_gtest(NAME io_synth_test SOURCES synth_test.cpp LIBS mmism_eval)
mmism_add_gtest(NAME io_vis_panel_test SOURCES vis_panel_test.cpp LIBS mmism_eval)
# decodes the JPEG to check the drawing
target_link_libraries(io_vis_panel_test PRIVATE ${OpenCV_LIBS})
target_include_directories(io_vis_panel_test PRIVATE ${OpenCV_INCLUDE_DIRS})
# The panel's drawing pieces against the OpenCV calls they replace (src/io/vis_text.h,
# src/io/vis_colour.h).
foreach(t vis_text vis_colour)
  mmism_add_gtest(NAME io_${t}_test SOURCES ${t}_test.cpp LIBS mmism_io)
  target_link_libraries(io_${t}_test PRIVATE ${OpenCV_LIBS})
  target_include_directories(io_${t}_test PRIVATE ${OpenCV_INCLUDE_DIRS})
endforeach()
