# Public API tests (include/mmism/mmism.h): bad input gives mmism::Error, one Model shared by
# threads, the input preparation of docs/model.md §0. Weights from tools/export.py --random.
mmism_add_golden(NAME model_weights SCRIPT tests/model/make_weights.py)
mmism_add_gtest(NAME model_api SOURCES test_model_api.cpp LIBS mmism FIXTURES model_weights)
