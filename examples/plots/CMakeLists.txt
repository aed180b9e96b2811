# Figures of the seed's examples, rendered from the example CSVs with gnuplot (one script per
# figure, each taking the gnuplot variables csv = CSV folder and out = output folder).
#   cmake --build <build> --target figures   runs the examples, then writes
#                                            ${DMPC_EXAMPLES_OUT}/figures/<figure>.svg and
#                                            ${DMPC_EXAMPLES_OUT}/figures/<animation>.gif
# Expects DMPC_EXAMPLES_OUT and the target run_examples from the including directory.
set(DMPC_FIGURES
    fig1_example2_first
    fig2_example2_all
    fig3_example3_continuous
    fig5_robot_initial
    fig6_robot_final
    fig7_pp02_states
    fig_robot_timeseries
    fig_example2_lagrangian_vs_exact
    fig_example5_offset_free
    fig_example6_quadruple_tank
    fig_example7_wood_berry)
# Animated GIFs (gnuplot's gif terminal, libgd).
set(DMPC_ANIMATIONS
    robot_animation)

find_program(GNUPLOT_EXECUTABLE gnuplot DOC "gnuplot, used by the `figures` target")
set(_figures_dir ${DMPC_EXAMPLES_OUT}/figures)

if(GNUPLOT_EXECUTABLE)
  set(_figure_commands)
  foreach(fig IN LISTS DMPC_FIGURES DMPC_ANIMATIONS)
    list(APPEND _figure_commands COMMAND ${GNUPLOT_EXECUTABLE} -e "csv='${DMPC_EXAMPLES_OUT}'"
         -e "out='${_figures_dir}'" ${CMAKE_CURRENT_SOURCE_DIR}/${fig}.gp)
  endforeach()
  add_custom_target(figures
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_figures_dir}
    ${_figure_commands}
    COMMAND ${CMAKE_COMMAND} -E echo "Figures written to ${_figures_dir}"
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    VERBATIM)
else()
  add_custom_target(figures
    COMMAND ${CMAKE_COMMAND} -E echo "gnuplot not found: CSVs are in ${DMPC_EXAMPLES_OUT}; install gnuplot (apt-get install gnuplot-nox) to render the figures"
    VERBATIM)
endif()
if(TARGET run_examples)
  add_dependencies(figures run_examples)
endif()

# figures.wellformed: render every figure from the CSVs the example tests write and check that
# each SVG exists, is non-empty and is a complete SVG document.
set(DMPC_FIGURES_TEST_CSV ${CMAKE_BINARY_DIR}/examples/test_out
    CACHE PATH "CSV folder figures.wellformed renders (where the example tests write)")
if(GNUPLOT_EXECUTABLE AND DMPC_BUILD_TESTS)
  string(REPLACE ";" "," _figure_list "${DMPC_FIGURES}")
  add_test(NAME figures.wellformed
           COMMAND ${CMAKE_COMMAND} -DGNUPLOT=${GNUPLOT_EXECUTABLE}
                   -DSCRIPTS=${CMAKE_CURRENT_SOURCE_DIR} -DCSV=${DMPC_FIGURES_TEST_CSV}
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/figures_test -DFIGURES=${_figure_list}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_svg.cmake)
  # Run after the example tests that write the CSVs when they are part of the same ctest run
  # (ctest ignores names it does not know; `ctest -R figures` alone uses whatever CSVs exist).
  set_tests_properties(figures.wellformed PROPERTIES DEPENDS
    "example.pp02;example.example2_wang;example.example3_wang_continuous;example.example4_robot;example.example5_offset_free;example.example6_quadruple_tank;example.example7_wood_berry")
  # figures.animation: the same for the animations: each GIF exists, starts with GIF89a, is
  # animated and stays under 1.5 MB.
  string(REPLACE ";" "," _animation_list "${DMPC_ANIMATIONS}")
  add_test(NAME figures.animation
           COMMAND ${CMAKE_COMMAND} -DGNUPLOT=${GNUPLOT_EXECUTABLE}
                   -DSCRIPTS=${CMAKE_CURRENT_SOURCE_DIR} -DCSV=${DMPC_FIGURES_TEST_CSV}
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/animations_test
                   -DANIMATIONS=${_animation_list}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_gif.cmake)
  set_tests_properties(figures.animation PROPERTIES DEPENDS example.example4_robot)
endif()
