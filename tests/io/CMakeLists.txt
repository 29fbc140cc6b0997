# Scene reader and synthetic scenes (src/io/scene*.cpp, src/io/synth.cpp).
mmism_add_gtest(NAME io_scene_reader_test SOURCES scene_reader_test.cpp LIBS mmism_io)
mmism_add_gtest(NAME io_synth_test SOURCES synth_test.cpp LIBS mmism_eval)
mmism_add_gtest(NAME io_vis_panel_test SOURCES vis_panel_test.cpp LIBS mmism_eval)
# decodes the JPEG to check the drawing
target_link_libraries(io_vis_panel_test PRIVATE ${OpenCV_LIBS})
target_include_directories(io_vis_panel_test PRIVATE ${OpenCV_INCLUDE_DIRS})
