# consumer.warnings: compiles tests/consumer/consumer.cpp the way a vendored dmpc reaches a user
# (dmpc's headers as plain -I, Eigen as -isystem like its imported target) with every warning
# flag a strict user turns on, as errors, for each compiler in COMPILERS and C++17 and C++20.
# The first compiler's C++17 build is compiled, linked and run; the other combinations are
# checked with -fsyntax-only (the warnings come from the front end; this keeps CI short).
#   cmake -DCOMPILERS="g++;clang++" -DINCLUDE=... -DEIGEN=... -DSOURCE=... -DWORK=... -P check.cmake
set(_flags -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion -Werror)
file(MAKE_DIRECTORY ${WORK})
set(_failed "")
set(_first TRUE)
foreach(cxx IN LISTS COMPILERS)
  foreach(std 17 20)
    if(_first)
      set(_mode -O1 ${SOURCE} -o ${WORK}/consumer)
    else()
      set(_mode -fsyntax-only ${SOURCE})
    endif()
    execute_process(COMMAND ${cxx} -std=c++${std} ${_flags} -I${INCLUDE} -isystem ${EIGEN} ${_mode}
                    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
    if(rc)
      list(APPEND _failed "${cxx} c++${std}")
      message("${cxx} -std=c++${std}: FAILED\n${err}")
    else()
      message("${cxx} -std=c++${std}: no warnings")
    endif()
    if(_first AND NOT rc)
      execute_process(COMMAND ${WORK}/consumer RESULT_VARIABLE rrc OUTPUT_VARIABLE rout
                      ERROR_VARIABLE rout)
      message("${rout}")
      if(rrc)
        list(APPEND _failed "running the consumer")
      endif()
    endif()
    set(_first FALSE)
  endforeach()
endforeach()
if(_failed)
  message(FATAL_ERROR "consumer.warnings failed: ${_failed}")
endif()
