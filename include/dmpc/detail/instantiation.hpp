#pragma once
/// \file
/// \brief Separate compilation (opt-in): the Scalar-only cores compiled once for `double`.
///
/// dmpc is header-only: every translation unit that uses a solver or a controller instantiates
/// and compiles its cores. A program with many such units can compile those cores once:
/// define `DMPC_SEPARATE_COMPILATION` in every unit (e.g. `target_compile_definitions(app
/// PRIVATE DMPC_SEPARATE_COMPILATION)`) and include `<dmpc/instantiate.hpp>` in exactly one
/// of them. The other units then declare the cores `extern template` and only link to them
/// (docs/performance.md, "Compile cost"). The same code is compiled, in one place instead of
/// in every unit; only double is covered (other scalars stay header-only). Without the macro
/// nothing changes.

/// `DMPC_EXTERN_TEMPLATE(decl)` at the end of a header names one explicit instantiation for
/// double: an explicit instantiation declaration (`extern template decl;`) under
/// DMPC_SEPARATE_COMPILATION, the definition (`template decl;`) in the unit that includes
/// <dmpc/instantiate.hpp>, nothing otherwise.
#define DMPC_DETAIL_INSTANTIATION_INCLUDED
#if defined(DMPC_INSTANTIATION_UNIT)
#define DMPC_EXTERN_TEMPLATE(...) template __VA_ARGS__;
#elif defined(DMPC_SEPARATE_COMPILATION)
#define DMPC_EXTERN_TEMPLATE(...) extern template __VA_ARGS__;
#else
#define DMPC_EXTERN_TEMPLATE(...)
#endif
