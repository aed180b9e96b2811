find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per area: few, large translation units keep the 2-core CI build short.
function(dmpc_add_gtest name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE dmpc::dmpc GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/examples)
  dmpc_project_warnings(${name})
  # Eigen's assertions stay on in every build type (the tests rely on them, e.g. the
  # EIGEN_RUNTIME_NO_MALLOC guard): a Release build of the tests is still a checked one.
  target_compile_options(${name} PRIVATE -UNDEBUG)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST
                       PROPERTIES ENVIRONMENT "DMPC_SHARED_DIR=${DMPC_SHARED_DIR}")
endfunction()

# ../shared (benchmark QP sequences) when present beside the checkout; tests skip without it.
get_filename_component(_shared "${PROJECT_SOURCE_DIR}/../shared" ABSOLUTE)
set(DMPC_SHARED_DIR "${_shared}" CACHE PATH "Folder holding bench/qp-sequences (optional)")

dmpc_add_gtest(foundation_test foundation_test.cpp)
dmpc_add_gtest(qp_test qp_test.cpp)
# QPs found by an independent battery (copied from ../shared/reliability: shared/ is optional).
target_compile_definitions(qp_test PRIVATE DMPC_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
# The reliability battery (Battery.* in qp_test) at 20 times its default size: a separate,
# labelled run (`ctest -L battery`), left out of the default and sanitizer presets.
add_test(NAME qp.battery_large COMMAND qp_test --gtest_filter=Battery.*)
set_tests_properties(qp.battery_large PROPERTIES ENVIRONMENT "DMPC_BATTERY_SCALE=20"
                                                 LABELS battery TIMEOUT 1800)
dmpc_add_gtest(controller_test controller_test.cpp)
dmpc_add_gtest(nonlinear_test nonlinear_test.cpp)
dmpc_add_gtest(place_observer_test place_observer_test.cpp)
# The allocation counter interposes malloc, which the sanitizers' runtime owns: not under them.
option(DMPC_SANITIZE "The build uses -fsanitize (skips tests that replace malloc)" OFF)
if(NOT DMPC_SANITIZE)
  dmpc_add_gtest(alloc_test alloc_test.cpp)
endif()
dmpc_add_gtest(dual_gradient_test dual_gradient_test.cpp)
dmpc_add_gtest(reliability_test reliability_test.cpp)
dmpc_add_gtest(estimation_test estimation_test.cpp)
dmpc_add_gtest(tracking_test tracking_test.cpp)
dmpc_add_gtest(transfer_function_test transfer_function_test.cpp)
dmpc_add_gtest(closed_loop_test closed_loop_test.cpp)
# EXPECT_THAT / HasSubstr (GoogleMock; Debian's libgmock-dev, which .ci/run installs)
target_link_libraries(transfer_function_test PRIVATE GTest::gmock)
target_link_libraries(closed_loop_test PRIVATE GTest::gmock)

# The README's usage snippet, extracted from README.md at configure time and compiled as is.
file(READ ${PROJECT_SOURCE_DIR}/README.md _readme)
string(REGEX MATCH "<!-- snippet:begin -->[^`]*```cpp\n(.*)\n```\n<!-- snippet:end -->" _m "${_readme}")
if(NOT CMAKE_MATCH_1)
  message(FATAL_ERROR "README.md: usage snippet between snippet markers not found")
endif()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/readme_snippet.cpp "${CMAKE_MATCH_1}\n")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/README.md)
add_executable(readme_snippet ${CMAKE_CURRENT_BINARY_DIR}/readme_snippet.cpp)
target_link_libraries(readme_snippet PRIVATE dmpc::dmpc)
dmpc_project_warnings(readme_snippet)
add_test(NAME readme.snippet COMMAND readme_snippet)

# The runnable snippets of docs/from-matlab.md, compiled as one program and run.
include(${CMAKE_CURRENT_SOURCE_DIR}/doc_snippets.cmake)

# Every public header compiles on its own.
file(GLOB_RECURSE _headers RELATIVE ${PROJECT_SOURCE_DIR}/include CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/include/dmpc/*.hpp)
add_test(NAME headers.self_contained
         COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER}
                 -DINCLUDE=${PROJECT_SOURCE_DIR}/include
                 -DEIGEN=$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>
                 "-DHEADERS=${_headers}"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_headers.cmake)

# A user's translation unit with dmpc's headers as plain -I under -Wall -Wextra -Wpedantic
# -Wshadow -Wconversion -Wsign-conversion -Werror: g++ and clang++ (when found), C++17 and C++20.
set(_consumer_compilers ${CMAKE_CXX_COMPILER})
find_program(DMPC_CLANGXX clang++ DOC "clang++ for the consumer.warnings test (optional)")
find_program(DMPC_GXX g++ DOC "g++ for the consumer.warnings test (optional)")
foreach(_cxx IN ITEMS ${DMPC_GXX} ${DMPC_CLANGXX})
  get_filename_component(_real_cxx ${_cxx} REALPATH)
  get_filename_component(_real_main ${CMAKE_CXX_COMPILER} REALPATH)
  if(NOT _real_cxx STREQUAL _real_main)
    list(APPEND _consumer_compilers ${_cxx})
  endif()
endforeach()
# One test per compiler and standard, so that ctest runs them beside the others; the first is
# a full -O1 build that is also run, the others stop after the front end.
set(_consumer_mode build)
foreach(_cxx IN LISTS _consumer_compilers)
  get_filename_component(_cxx_real ${_cxx} REALPATH)
  get_filename_component(_cxx_name ${_cxx_real} NAME)
  if(_cxx_name MATCHES "clang")
    set(_cxx_name clang)
  elseif(_cxx_name MATCHES "g\\+\\+")
    set(_cxx_name gcc)
  endif()
  foreach(_std 17 20)
    add_test(NAME consumer.warnings.${_cxx_name}_cxx${_std}
             COMMAND ${CMAKE_COMMAND} -DCXX=${_cxx} -DSTD=${_std} -DMODE=${_consumer_mode}
                     -DINCLUDE=${PROJECT_SOURCE_DIR}/include
                     -DEIGEN=$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>
                     -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer/consumer.cpp
                     -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer_${_cxx_name}_${_std}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/check.cmake)
    set_tests_properties(consumer.warnings.${_cxx_name}_cxx${_std} PROPERTIES TIMEOUT 900)
    set(_consumer_mode syntax)
  endforeach()
endforeach()

# Compile-cost probes (tools/compile_cost): they must keep compiling; their cost is measured by
# tools/compile_cost/measure.sh, not here.
foreach(_probe controller_probe unconstrained_probe)
  add_executable(${_probe} ${PROJECT_SOURCE_DIR}/tools/compile_cost/${_probe}.cpp)
  target_link_libraries(${_probe} PRIVATE dmpc::dmpc)
  dmpc_project_warnings(${_probe})
  add_test(NAME compile_cost.${_probe} COMMAND ${_probe})
endforeach()

# Separate compilation (include/dmpc/instantiate.hpp): the instantiation unit, compiled once;
# the consumer file of consumer.warnings built against it with DMPC_SEPARATE_COMPILATION (every
# extern declaration it reaches must match its definition, the program must link and run), and
# the probe's object checked with nm: the cores are referenced, not compiled, in the user's unit.
# Not under the sanitizers: the same code as the header-only build, only compiled elsewhere.
if(NOT DMPC_SANITIZE)
  add_library(dmpc_instances OBJECT separate/instances.cpp)
  target_link_libraries(dmpc_instances PRIVATE dmpc::dmpc)
  target_compile_definitions(dmpc_instances PRIVATE DMPC_SEPARATE_COMPILATION)
  dmpc_project_warnings(dmpc_instances)
  add_executable(separate_consumer consumer/consumer.cpp $<TARGET_OBJECTS:dmpc_instances>)
  target_link_libraries(separate_consumer PRIVATE dmpc::dmpc)
  target_compile_definitions(separate_consumer PRIVATE DMPC_SEPARATE_COMPILATION)
  dmpc_project_warnings(separate_consumer)
  add_test(NAME separate_compilation.consumer COMMAND separate_consumer)
  if(CMAKE_NM)
    add_test(NAME separate_compilation.extern
             COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER} -DNM=${CMAKE_NM}
                     -DINCLUDE=${PROJECT_SOURCE_DIR}/include
                     -DEIGEN=$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>
                     -DSOURCE=${PROJECT_SOURCE_DIR}/tools/compile_cost/controller_probe.cpp
                     "-DINSTANCES=$<TARGET_OBJECTS:dmpc_instances>"
                     -DWORK=${CMAKE_CURRENT_BINARY_DIR}/separate_extern
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/separate/check.cmake)
    set_tests_properties(separate_compilation.extern PROPERTIES TIMEOUT 600)
  endif()
endif()

# Consuming dmpc: installed + find_package, and add_subdirectory.
add_test(NAME package.find_package
         COMMAND ${CMAKE_COMMAND} -DMODE=install -DDMPC_BUILD=${PROJECT_BINARY_DIR}
                 -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/package
                 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/package_install
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/package/run.cmake)
add_test(NAME package.add_subdirectory
         COMMAND ${CMAKE_COMMAND} -DMODE=subdirectory -DDMPC_SOURCE=${PROJECT_SOURCE_DIR}
                 -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/package
                 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/package_subdir
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/package/run.cmake)
set_tests_properties(package.find_package package.add_subdirectory PROPERTIES TIMEOUT 600)

# Under the sanitizers (clang, -O1 by the preset) the test programs whose tests run in
# milliseconds are built at -O0: for them the optimiser is most of the compile time
# (controller_test: 86 s of CPU at -O1, 33 s at -O0, ASan+UBSan) while their run time stays
# small; -O0 hides no undefined behaviour. The ones that run long (qp_test's battery,
# reliability_test's soak, the random place/estimation/GPAD tests) keep -O1: at -O0 qp_test
# would run 177 s instead of 30 s.
if(DMPC_SANITIZE)
  foreach(_t IN ITEMS foundation_test controller_test nonlinear_test tracking_test doc_snippets
                 readme_snippet controller_probe unconstrained_probe)
    if(TARGET ${_t})
      target_compile_options(${_t} PRIVATE -O0)
    endif()
  endforeach()
endif()
