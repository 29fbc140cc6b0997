# Scene reader and synthetic scenes (src/io/scene*.cpp, src/io/synth.cpp).
mmism_add_gtest(NAME io_scene_reader_test SOURCES scene_reader_test.cpp LIBS mmism_io)
mmism_add_gtest(NAME io_synth_test SOURCES synth_test.cpp LIBS mmism_eval)
