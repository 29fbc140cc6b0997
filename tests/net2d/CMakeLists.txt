# 2D network tests: goldens from the PyTorch reference / torchvision (make_golden.py).
mmism_add_golden(NAME net2d SCRIPT tests/net2d/make_golden.py)
mmism_add_gtest(NAME net2d_regnet SOURCES test_regnet.cpp LIBS mmism FIXTURES net2d)
mmism_add_gtest(NAME net2d_modules SOURCES test_modules.cpp LIBS mmism FIXTURES net2d)
mmism_add_gtest(NAME net2d_pose_decode SOURCES test_pose_decode.cpp LIBS mmism FIXTURES net2d)
mmism_add_gtest(NAME net2d_network SOURCES test_network2d.cpp LIBS mmism FIXTURES net2d)
mmism_add_gtest(NAME net2d_no_alloc SOURCES test_no_alloc.cpp ${CMAKE_SOURCE_DIR}/tests/common/alloc_counter.cpp LIBS mmism FIXTURES net2d)
