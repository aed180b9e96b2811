#pragma once
/// \file
/// \brief The one translation unit of separate compilation: include this header, first and
/// alone, in one source file of a program whose other units define DMPC_SEPARATE_COMPILATION
/// (see detail/instantiation.hpp). It compiles every core that those units declare
/// `extern template`.
///
/// \code
/// // dmpc_instances.cpp, compiled with -DDMPC_SEPARATE_COMPILATION like the rest
/// #include <dmpc/instantiate.hpp>
/// \endcode

#if defined(DMPC_DETAIL_INSTANTIATION_INCLUDED)
#error "<dmpc/instantiate.hpp> must be the first dmpc header of its translation unit"
#endif
#define DMPC_INSTANTIATION_UNIT
#include "dmpc/dmpc.hpp"
