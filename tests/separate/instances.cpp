// The instantiation unit of separate compilation (include/dmpc/instantiate.hpp): the cores that
// units built with DMPC_SEPARATE_COMPILATION declare `extern template`, compiled once for double.
#include <dmpc/instantiate.hpp>
