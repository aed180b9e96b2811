cmake_minimum_required(VERSION 3.16)
project(dmpc VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Header-only model predictive control on Eigen")

# Tests, examples and benchmarks default ON only when dmpc is the top-level project.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(DMPC_TOP_LEVEL ON)
else()
  set(DMPC_TOP_LEVEL OFF)
endif()
# Whether the user chose the tests / benchmarks explicitly: then a missing GoogleTest or Google
# Benchmark is an error; left at their defaults, they are skipped with a message instead, so
# that the plain `cmake -S . -B build` of a user without them still builds the library and
# examples.
# (Remembered across re-configures in an internal cache entry.)
foreach(_dmpc_opt TESTS BENCHMARKS)
  if(NOT DEFINED DMPC_BUILD_${_dmpc_opt} AND NOT DEFINED _DMPC_${_dmpc_opt}_DEFAULTED)
    set(_DMPC_${_dmpc_opt}_DEFAULTED ON CACHE INTERNAL "DMPC_BUILD_${_dmpc_opt} left at its default")
  endif()
endforeach()
option(DMPC_BUILD_TESTS "Build dmpc's tests" ${DMPC_TOP_LEVEL})
option(DMPC_BUILD_EXAMPLES "Build dmpc's examples" ${DMPC_TOP_LEVEL})
option(DMPC_BUILD_BENCHMARKS "Build dmpc's benchmarks" ${DMPC_TOP_LEVEL})
option(DMPC_INSTALL "Generate dmpc's install rules" ${DMPC_TOP_LEVEL})
# -Werror for dmpc's own targets (tests, examples, benchmarks) only when asked: the presets and
# CI turn it on; a user's build never fails because a compiler grew a new warning.
option(DMPC_WERROR "Treat warnings as errors in dmpc's own targets" OFF)

if(DMPC_BUILD_TESTS AND _DMPC_TESTS_DEFAULTED)
  find_package(GTest QUIET)
  if(NOT GTest_FOUND)
    message(STATUS "dmpc: GoogleTest not found: tests skipped (set DMPC_BUILD_TESTS=ON to require them)")
    set(DMPC_BUILD_TESTS OFF)
  endif()
endif()
if(DMPC_BUILD_BENCHMARKS AND _DMPC_BENCHMARKS_DEFAULTED)
  find_package(benchmark QUIET)
  if(NOT benchmark_FOUND)
    message(STATUS "dmpc: Google Benchmark not found: benchmarks skipped (set DMPC_BUILD_BENCHMARKS=ON to require it)")
    set(DMPC_BUILD_BENCHMARKS OFF)
  endif()
endif()

include(GNUInstallDirs)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_library(dmpc INTERFACE)
add_library(dmpc::dmpc ALIAS dmpc)
target_compile_features(dmpc INTERFACE cxx_std_17)
target_include_directories(dmpc INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(dmpc INTERFACE Eigen3::Eigen)

if(DMPC_INSTALL)
  include(CMakePackageConfigHelpers)
  set(DMPC_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/dmpc)
  install(DIRECTORY include/dmpc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(TARGETS dmpc EXPORT dmpcTargets)
  install(EXPORT dmpcTargets NAMESPACE dmpc:: DESTINATION ${DMPC_CMAKE_DIR})
  configure_package_config_file(cmake/dmpcConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/dmpcConfig.cmake INSTALL_DESTINATION ${DMPC_CMAKE_DIR})
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/dmpcConfigVersion.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion ARCH_INDEPENDENT)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/dmpcConfig.cmake
                ${CMAKE_CURRENT_BINARY_DIR}/dmpcConfigVersion.cmake
          DESTINATION ${DMPC_CMAKE_DIR})
  install(FILES LICENSE README.md DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/dmpc)
endif()

# Warnings for dmpc's own targets only (errors with DMPC_WERROR); consumers never see these.
# g++ 12 at -O2 (RelWithDebInfo) reports -Wuse-after-free inside Eigen's Memory.h wherever a
# product temporary is freed within an expression (a known false positive of that release with
# Eigen 3.4, e.g. yixuan/spectra#141); which of the tests' lines it hits moves with inlining, so
# it is switched off for g++ >= 12 (where the warning exists), for dmpc's own targets only.
set(DMPC_GCC12_NO_UAF
    $<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_GREATER_EQUAL:$<CXX_COMPILER_VERSION>,12>>:-Wno-use-after-free>)
function(dmpc_project_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic ${DMPC_GCC12_NO_UAF}
                         $<$<BOOL:${DMPC_WERROR}>:-Werror>)
endfunction()

if(DMPC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DMPC_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
# Benchmarks (Google Benchmark) live beside the tests and reuse their helpers.
if(DMPC_BUILD_BENCHMARKS AND DMPC_BUILD_TESTS)
  add_subdirectory(tests/benchmarks)
endif()
# API reference: `cmake --build <dir> --target docs` (Doxygen; not part of the default build).
if(DMPC_TOP_LEVEL)
  add_subdirectory(docs)
endif()
