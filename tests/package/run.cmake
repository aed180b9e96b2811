# Builds and runs the consumer project in tests/package against dmpc, either installed to a
# temporary prefix (MODE=install, found with find_package) or through add_subdirectory.
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
function(run)
  execute_process(COMMAND ${ARGV} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(rc)
    message(FATAL_ERROR "failed (${rc}): ${ARGV}\n${out}")
  endif()
  message("${out}")
endfunction()
if(MODE STREQUAL "install")
  run(${CMAKE_COMMAND} --install ${DMPC_BUILD} --prefix ${WORK}/prefix)
  # The licence travels with the package.
  file(GLOB _license ${WORK}/prefix/share/doc/dmpc/LICENSE)
  if(NOT _license)
    message(FATAL_ERROR "LICENSE not installed to share/doc/dmpc")
  endif()
  run(${CMAKE_COMMAND} -S ${SOURCE} -B ${WORK}/build -DCMAKE_PREFIX_PATH=${WORK}/prefix
      -DCONSUME=find_package)
else()
  run(${CMAKE_COMMAND} -S ${SOURCE} -B ${WORK}/build -DCONSUME=add_subdirectory
      -DDMPC_SOURCE=${DMPC_SOURCE})
endif()
run(${CMAKE_COMMAND} --build ${WORK}/build)
run(${WORK}/build/consumer)
