# separate_compilation.extern: a user's translation unit built with DMPC_SEPARATE_COMPILATION
# leaves the Scalar-only cores to the instantiation unit (include/dmpc/instantiate.hpp), and the
# program linked that way prints what the header-only one prints.
#   cmake -DCXX=... -DNM=... -DINCLUDE=... -DEIGEN=... -DSOURCE=... -DINSTANCES=<object>
#         -DWORK=... -P check.cmake
# SOURCE is compiled at -O2 twice, header-only and with the macro; nm must show the solver's
# solve and detail::multiply defined (weak) in the first object and undefined in the second.
file(MAKE_DIRECTORY ${WORK})
set(_common -std=c++17 -O2 -I${INCLUDE} -isystem ${EIGEN} -c ${SOURCE})
foreach(_mode header separate)
  set(_def)
  if(_mode STREQUAL "separate")
    set(_def -DDMPC_SEPARATE_COMPILATION)
  endif()
  execute_process(COMMAND ${CXX} ${_common} ${_def} -o ${WORK}/${_mode}.o RESULT_VARIABLE rc
                  ERROR_VARIABLE err)
  if(rc)
    message(FATAL_ERROR "${_mode}: compile failed\n${err}")
  endif()
  execute_process(COMMAND ${NM} ${WORK}/${_mode}.o OUTPUT_VARIABLE syms RESULT_VARIABLE rc)
  if(rc)
    message(FATAL_ERROR "${NM} failed on ${_mode}.o")
  endif()
  # Mangled prefixes of DualActiveSetSolver<double>::solve(...) and detail::multiply<double>.
  foreach(_sym _ZN4dmpc19DualActiveSetSolverIdE5solveE _ZN4dmpc6detail8multiplyIdEE)
    string(REGEX MATCH "\n[0-9a-f]* *[WTt] ${_sym}" _def_line "\n${syms}")
    string(REGEX MATCH "\n *U ${_sym}" _undef_line "\n${syms}")
    if(_mode STREQUAL "header" AND NOT _def_line)
      message(FATAL_ERROR "header-only: ${_sym}... is not defined in the user's object")
    endif()
    if(_mode STREQUAL "separate" AND (_def_line OR NOT _undef_line))
      message(FATAL_ERROR "DMPC_SEPARATE_COMPILATION: ${_sym}... is still compiled in the "
                          "user's object (or not referenced)")
    endif()
  endforeach()
endforeach()
execute_process(COMMAND ${CXX} ${WORK}/header.o -o ${WORK}/header RESULT_VARIABLE rc1)
execute_process(COMMAND ${CXX} ${WORK}/separate.o ${INSTANCES} -o ${WORK}/separate
                RESULT_VARIABLE rc2 ERROR_VARIABLE err)
if(rc1 OR rc2)
  message(FATAL_ERROR "link failed\n${err}")
endif()
execute_process(COMMAND ${WORK}/header OUTPUT_VARIABLE out1 RESULT_VARIABLE r1)
execute_process(COMMAND ${WORK}/separate OUTPUT_VARIABLE out2 RESULT_VARIABLE r2)
if(NOT out1 STREQUAL out2 OR NOT r1 EQUAL r2)
  message(FATAL_ERROR "results differ: header-only '${out1}' (${r1}), separate '${out2}' (${r2})")
endif()
message("separate compilation: cores left to the instantiation unit; both print ${out1}")
