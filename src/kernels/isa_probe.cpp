// Compiled into every ISA variant like the other kernels, so a call lands in the chosen one.
#include <Eigen/Core>

#include "src/kernels/isa.h"

namespace mmism {
namespace kern {

int kernel_packet_floats() { return Eigen::internal::packet_traits<float>::size; }

}  // namespace kern
}  // namespace mmism
