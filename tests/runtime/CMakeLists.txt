# The runtime's own logic (no goldens): the thread-team governor on simulated frame times.
mmism_add_gtest(NAME runtime_team_governor SOURCES test_team_governor.cpp LIBS mmism_runtime)
