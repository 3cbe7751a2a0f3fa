# station: the `station` executable (CLI) and, from the next issue on, its server library.
add_executable(station main.cc args.cc commands.cc bench.cc)
target_compile_options(station PRIVATE ${TRA_WARNINGS})
target_link_libraries(station PRIVATE tra_sim nlohmann_json::nlohmann_json)

# the command line, run as a user runs it: good commands do their job, bad ones say what is wrong
function(station_cli_test name expected)
  add_test(NAME cli_${name} COMMAND sh -c "${ARGN}")
  set_tests_properties(cli_${name} PROPERTIES PASS_REGULAR_EXPRESSION "${expected}" LABELS "station")
endfunction()
set(STATION $<TARGET_FILE:station>)
set(CLI_OUT ${CMAKE_CURRENT_BINARY_DIR}/cli_out)
station_cli_test(unknown_command "unknown command 'fly'" "${STATION} fly 2>&1; echo exit=$?")
station_cli_test(unknown_flag "unknown flag --bogus.*exit=2" "${STATION} render --scene drawer --bogus 1 2>&1; echo exit=$?")
station_cli_test(bad_size "--size: expected WxH like 256x256, got '12by4'" "${STATION} render --scene drawer --size 12by4 --out x.png 2>&1")
station_cli_test(missing_value "--episodes needs a value" "${STATION} demos --scene drawer --task open_drawer --episodes 2>&1")
station_cli_test(unknown_scene "scene 'atlantis': no manifest" "${STATION} render --scene atlantis --out x.png 2>&1")
station_cli_test(unknown_task "unknown task 'fly'.*open_drawer" "${STATION} demos --scene drawer --task fly --out ${CLI_OUT} 2>&1")
station_cli_test(bad_egl_platform "--egl: invalid EGL platform .vulkan.*exit=2" "${STATION} render --scene drawer --egl vulkan --out x.png 2>&1; echo exit=$?")
station_cli_test(render_writes_png "PNG image data, 320 x 240"
  "mkdir -p ${CLI_OUT} && ${STATION} render --scene semantic_generalization --camera wrist --size 320x240 --seed 2 --out ${CLI_OUT}/frame.png >/dev/null 2>&1 && file ${CLI_OUT}/frame.png")
station_cli_test(demos_write_episodes "3/3 successful.*files=3"
  "rm -rf ${CLI_OUT}/demos && ${STATION} demos --scene drawer --task close_drawer --episodes 3 --out ${CLI_OUT}/demos 2>&1; echo files=$(ls ${CLI_OUT}/demos | wc -l)")
station_cli_test(showcase_writes_video_and_sheet "video .*\\.mp4 \\(h264.*sheet .*-sheet\\.png.*bytes=[1-9]"
  "${STATION} showcase --out ${CLI_OUT}/show --size 320x240 2>&1; echo bytes=$(stat -c %s ${CLI_OUT}/show/*.mp4)")
station_cli_test(bench_prints_json "\"overhead\".*\"256x256_fps\".*\"episodes_per_s\"" "${STATION} bench --quick 2>/dev/null")
set_tests_properties(cli_bench_prints_json PROPERTIES LABELS "station;slow" TIMEOUT 900)
