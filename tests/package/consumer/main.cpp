// Loads a weights file through the installed public header only; prints the tasks it holds.
#include <mmism/mmism.h>

#include <cstdio>

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  try {
    auto model = mmism::Model::load(argv[1]);
    std::printf("%s\n", model->available_tasks().str().c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
}
