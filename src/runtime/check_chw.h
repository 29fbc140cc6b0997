// The shape check of a module's input and output views (backbones, heads).
#pragma once
#include <stdexcept>
#include <string>

#include "src/runtime/tensor.h"

namespace mmism {

// Throws invalid_argument "<owner>: <what> must be CxHxW, got cxhxw" unless v is a view (data
// set) of shape c x h x w. Plain C strings: the check runs on every forward pass, which must not
// allocate.
inline void check_chw(ConstCHW v, int c, int h, int w, const char* owner, const char* what) {
  if (!v.data || v.c != c || v.h != h || v.w != w)
    throw std::invalid_argument(std::string(owner) + ": " + what + " must be " + std::to_string(c) +
                                "x" + std::to_string(h) + "x" + std::to_string(w) + ", got " +
                                std::to_string(v.c) + "x" + std::to_string(v.h) + "x" +
                                std::to_string(v.w));
}

}  // namespace mmism
