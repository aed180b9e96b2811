# consumer.warnings.*: compiles tests/consumer/consumer.cpp the way a vendored dmpc reaches a user
# (dmpc's headers as plain -I, Eigen as -isystem like its imported target) with every warning
# flag a strict user turns on, as errors: one compiler (CXX) and one standard (STD) per test.
# MODE=build compiles at -O1 (flow-sensitive warnings), links and runs the program; MODE=syntax
# stops after the front end (-fsyntax-only), where the conversion and shadowing warnings arise.
#   cmake -DCXX=g++ -DSTD=17 -DMODE=build -DINCLUDE=... -DEIGEN=... -DSOURCE=... -DWORK=... -P check.cmake
set(_flags -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion -Werror)
file(MAKE_DIRECTORY ${WORK})
if(MODE STREQUAL "build")
  set(_mode -O1 ${SOURCE} -o ${WORK}/consumer)
else()
  set(_mode -fsyntax-only ${SOURCE})
endif()
execute_process(COMMAND ${CXX} -std=c++${STD} ${_flags} -I${INCLUDE} -isystem ${EIGEN} ${_mode}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc)
  message(FATAL_ERROR "${CXX} -std=c++${STD}: warnings or errors\n${err}")
endif()
message("${CXX} -std=c++${STD} (${MODE}): no warnings")
if(MODE STREQUAL "build")
  execute_process(COMMAND ${WORK}/consumer RESULT_VARIABLE rrc OUTPUT_VARIABLE rout
                  ERROR_VARIABLE rout)
  message("${rout}")
  if(rrc)
    message(FATAL_ERROR "the consumer program failed (${rrc})")
  endif()
endif()
