# Example programs, one per seed problem. Each takes `--out DIR` and writes its CSVs there.
set(DMPC_EXAMPLES pp01 pp02 pp03 pp04 pp05 pp06 pp07 pp08 pp09 pp10 example1_two_state
    example2_wang example3_wang_continuous example4_robot example5_offset_free
    example6_quadruple_tank example7_wood_berry)
set(DMPC_EXAMPLES_OUT ${CMAKE_CURRENT_BINARY_DIR}/out CACHE PATH "Where run_examples writes CSVs")

set(_run_commands)
foreach(ex IN LISTS DMPC_EXAMPLES)
  add_executable(${ex} ${ex}.cpp)
  target_link_libraries(${ex} PRIVATE dmpc::dmpc)
  dmpc_project_warnings(${ex})
  list(APPEND _run_commands COMMAND ${ex} --out ${DMPC_EXAMPLES_OUT})
  if(DMPC_BUILD_TESTS)
    add_test(NAME example.${ex} COMMAND ${ex} --out ${CMAKE_CURRENT_BINARY_DIR}/test_out)
    set_tests_properties(example.${ex} PROPERTIES FIXTURES_REQUIRED example_out_dir)
  endif()
endforeach()

if(DMPC_BUILD_TESTS)
  add_test(NAME example.make_out_dir
           COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/test_out)
  set_tests_properties(example.make_out_dir PROPERTIES FIXTURES_SETUP example_out_dir)
endif()

# `cmake --build --preset examples` (or the `examples` workflow) runs every example.
add_custom_target(run_examples
  COMMAND ${CMAKE_COMMAND} -E make_directory ${DMPC_EXAMPLES_OUT}
  ${_run_commands}
  COMMAND ${CMAKE_COMMAND} -E echo "Example CSVs written to ${DMPC_EXAMPLES_OUT}"
  DEPENDS ${DMPC_EXAMPLES}
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
  VERBATIM)

# `figures`: renders the seed's figures from the CSVs with gnuplot (examples/plots/).
add_subdirectory(plots)
