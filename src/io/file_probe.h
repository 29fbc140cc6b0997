// Telling "missing" from "unreadable": an input file that does not exist is optional or a
// clear "missing" error, but one that exists and cannot be read (a symlink loop, permission
// denied, a folder or FIFO where a file belongs) is always an error naming the file and errno.
#pragma once
#include <string>

namespace mmism::io {

// True for a regular file, false when nothing is there (ENOENT, ENOTDIR). Throws FrameError
// "<path>: cannot read <what>: <strerror>" for any other stat() failure and "<path>: <what>
// is not a regular file" for a folder, FIFO, socket or device.
bool file_present(const std::string& path, const char* what);

// The whole file; throws FrameError naming the file, what it is and errno (missing included).
std::string read_file_bytes(const std::string& path, const char* what);

}  // namespace mmism::io
