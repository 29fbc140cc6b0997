// Telling "missing" from "unreadable": an input file that does not exist is optional or a
// clear "missing" error, but one that exists and cannot be read (a symlink loop, permission
// denied, a folder or FIFO where a file belongs) is always an error naming the file and errno.
#pragma once
#include <filesystem>
#include <string>

namespace mmism::io {

// True for a regular file, false when nothing is there (ENOENT, ENOTDIR). Throws FrameError
// "<path>: cannot read <what>: <strerror>" for any other stat() failure and "<path>: <what>
// is not a regular file" for a folder, FIFO, socket or device.
bool file_present(const std::string& path, const char* what);

// Quiet probes, for optional inputs whose absence is not an error: a regular file / a folder
// is at p (false also when p cannot be examined).
bool regular_file_at(const std::filesystem::path& p);
bool folder_at(const std::filesystem::path& p);

// The whole file; throws FrameError naming the file, what it is and errno (missing included).
std::string read_file_bytes(const std::string& path, const char* what);

}  // namespace mmism::io
