# station: the `station` executable and its library, in rooms by role (README.md beside this
# file): every sub-folder's sources make one library; cli/main.cc is the executable.
file(GLOB TRA_STATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cc)
list(FILTER TRA_STATION_SOURCES EXCLUDE REGEX "/test/")
list(REMOVE_ITEM TRA_STATION_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cc)
# the ROS 2 message types of the DDS bridge, compiled by idlc into C (ros2_messages.h, ...)
idlc_generate(TARGET tra_dds_idl
              FILES ${CMAKE_CURRENT_SOURCE_DIR}/dds/idl/ros2_messages.idl
                    ${CMAKE_CURRENT_SOURCE_DIR}/dds/idl/tra_station.idl
              INCLUDES ${CMAKE_CURRENT_SOURCE_DIR}/dds/idl
              DEFAULT_EXTENSIBILITY final)
# compiled once here (idlc's target hands its sources to every consumer)
add_library(tra_dds_types STATIC)
target_link_libraries(tra_dds_types PRIVATE tra_dds_idl PUBLIC CycloneDDS::ddsc)
target_include_directories(tra_dds_types PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
add_library(tra_station STATIC ${TRA_STATION_SOURCES})
target_include_directories(tra_station PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(tra_station PRIVATE ${TRA_WARNINGS})
# `station bench --policy` times the trainer against this script in Debian's python3-torch (the
# benchmark's reference side only; --reference overrides it)
target_compile_definitions(tra_station PRIVATE TRA_WEB_DIR="${CMAKE_BINARY_DIR}/web"
                                               TRA_POLICY_REFERENCE="${PROJECT_SOURCE_DIR}/policy/bench/reference_train.py"
                                               BOOST_BEAST_USE_STD_STRING_VIEW)
target_include_directories(tra_station SYSTEM PRIVATE ${Boost_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(tra_station
  PUBLIC tra_sim tra_policy nlohmann_json::nlohmann_json Threads::Threads tra_dds_types
  PRIVATE SQLite::SQLite3 OpenSSL::SSL OpenSSL::Crypto ${OpenCV_LIBS})

add_executable(station cli/main.cc)
target_compile_options(station PRIVATE ${TRA_WARNINGS})
target_link_libraries(station PRIVATE tra_station)

file(GLOB TRA_STATION_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cc)
tra_gtests(SOURCES ${TRA_STATION_TESTS} LABEL station DEPENDS station
           LIBRARIES tra_station SQLite::SQLite3 OpenSSL::SSL OpenSSL::Crypto ${OpenCV_LIBS}
           SYSTEM_INCLUDES ${Boost_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS}
           DEFINITIONS STATION_BINARY="$<TARGET_FILE:station>"
                       TRA_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/test/data"
                       TRA_SLURM_DIR="${CMAKE_CURRENT_SOURCE_DIR}/slurm"
                       BOOST_BEAST_USE_STD_STRING_VIEW)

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
  "rm -rf ${CLI_OUT}/demos && ${STATION} demos --scene drawer --task close_drawer --episodes 3 --out ${CLI_OUT}/demos 2>&1; echo files=$(ls ${CLI_OUT}/demos/*.h5 | wc -l)")
station_cli_test(demos_training_set "open_drawer +1/1 successful.*put_mushroom_in_drawer +1/1 successful.*close_drawer +1/1 successful.*3/3 successful.*files=3.*exported 3 episodes"
  "D=${CLI_OUT}/training && rm -rf $D $D-out && ${STATION} demos --scene drawer --tasks training --episodes-per-task 1 --workers 2 --no-frames --out $D 2>&1; echo files=$(ls $D/*-drawer-open_drawer-s0.h5 $D/*-drawer-put_mushroom_in_drawer-s0.h5 $D/*-drawer-close_drawer-s0.h5 | wc -l) && ${STATION} export --recordings $D --out $D-out --kind demo 2>&1")
station_cli_test(demos_noise_runs "steps +[0-9]+ +success [01].*[01]/1 successful"
  "${STATION} demos --scene drawer --task open_drawer --episodes 1 --noise 0.01 --no-frames --out ${CLI_OUT}/noisy 2>&1")
station_cli_test(demos_compositional_task "--task: task 'food_in_bowl' is compositional: compositional tasks never enter a training set.*exit=2"
  "${STATION} demos --scene semantic_generalization --task food_in_bowl --out ${CLI_OUT}/x 2>&1; echo exit=$?")
station_cli_test(demos_compositional_in_tasks "--tasks: task 'everything_in_bowl' is compositional.*exit=2"
  "${STATION} demos --scene semantic_generalization --tasks put_corn_in_bowl,everything_in_bowl --out ${CLI_OUT}/x 2>&1; echo exit=$?")
station_cli_test(demos_unknown_task_in_tasks "--tasks: scene 'drawer': unknown task 'fly'.*exit=2"
  "${STATION} demos --scene drawer --tasks open_drawer,fly --out ${CLI_OUT}/x 2>&1; echo exit=$?")
station_cli_test(demos_task_takes_one "--task: one task id, got 'open_drawer,close_drawer' \\(--tasks takes a list\\).*exit=2"
  "${STATION} demos --scene drawer --task open_drawer,close_drawer --out ${CLI_OUT}/x 2>&1; echo exit=$?")
# `train --tasks` reads its list as `demos --tasks` does (base/task_list.h)
station_cli_test(train_task_listed_twice "--tasks: task 'open_drawer' is listed twice.*exit=2"
  "${STATION} train --data ${CLI_OUT}/none --out ${CLI_OUT}/x.pt --tasks open_drawer,open_drawer 2>&1; echo exit=$?")
station_cli_test(train_training_needs_a_scene "--tasks training: the training set is a scene's; give --scene.*exit=2"
  "${STATION} train --data ${CLI_OUT}/none --out ${CLI_OUT}/x.pt --tasks training 2>&1; echo exit=$?")
station_cli_test(train_unknown_task_of_scene "--tasks: scene 'drawer': unknown task 'fly'.*exit=2"
  "${STATION} train --data ${CLI_OUT}/none --out ${CLI_OUT}/x.pt --scene drawer --tasks open_drawer,fly 2>&1; echo exit=$?")
station_cli_test(train_compositional_task "--tasks: task 'everything_in_bowl' is compositional.*exit=2"
  "${STATION} train --data ${CLI_OUT}/none --out ${CLI_OUT}/x.pt --scene semantic_generalization --tasks everything_in_bowl 2>&1; echo exit=$?")
station_cli_test(demos_task_and_tasks "--task and --tasks: give one of them.*exit=2"
  "${STATION} demos --scene drawer --task open_drawer --tasks training --out ${CLI_OUT}/x 2>&1; echo exit=$?")
station_cli_test(demos_zero_workers "--workers: 0 is outside \\[1, 256\\].*exit=2"
  "${STATION} demos --scene drawer --tasks training --workers 0 --out ${CLI_OUT}/x 2>&1; echo exit=$?")
station_cli_test(demos_negative_noise "--noise: expected a standard deviation in metres.*got '-1'.*exit=2"
  "${STATION} demos --scene drawer --task open_drawer --noise -1 --out ${CLI_OUT}/x 2>&1; echo exit=$?")
station_cli_test(demos_bad_noise "--noise: expected a standard deviation in metres.*got 'abc'.*exit=2"
  "${STATION} demos --scene drawer --task open_drawer --noise abc --out ${CLI_OUT}/x 2>&1; echo exit=$?")
station_cli_test(showcase_writes_video_and_sheet "video .*\\.mp4 \\(h264.*sheet .*-sheet\\.png.*bytes=[1-9]"
  "${STATION} showcase --out ${CLI_OUT}/show --size 320x240 2>&1; echo bytes=$(stat -c %s ${CLI_OUT}/show/*.mp4)")
station_cli_test(bench_prints_json "\"overhead\".*\"256x256_fps\".*\"episodes_per_s\".*\"bullet\": {.*\"control_steps_per_s\".*\"bullet_time_per_step_over_mujoco\"" "${STATION} bench --quick 2>/dev/null")
set_tests_properties(cli_bench_prints_json PROPERTIES LABELS "station;slow" TIMEOUT 900)
station_cli_test(bench_policy_flag_alone "--steps: only with --policy.*exit=2" "${STATION} bench --steps 3 2>&1; echo exit=$?")
station_cli_test(bench_policy_prints_json "\"cpp\".*\"python\".*\"parameters_match\": true.*\"act_ms\".*\"problems\": \\[\\]"
  "${STATION} bench --policy --steps 1 --rounds 1 --batch 8 --threads 1 --inference-steps 2 2>/dev/null")
set_tests_properties(cli_bench_policy_prints_json PROPERTIES LABELS "station;slow" TIMEOUT 600)
station_cli_test(bench_eval_prints_json "\"kind\": \"rigid\".*\"mode\": \"state\".*\"episodes_per_hour\".*\"kind\": \"cloth\".*\"mode\": \"pixels\""
  "${STATION} bench --eval --seeds 1 2>/dev/null")
set_tests_properties(cli_bench_eval_prints_json PROPERTIES LABELS "station;slow" TIMEOUT 900)
station_cli_test(bench_eval_flag_alone "--seeds: only with --eval.*exit=2" "${STATION} bench --seeds 3 2>&1; echo exit=$?")
station_cli_test(leaderboard_not_a_store "--recordings: '/nonexistent-store' is not an episode store.*exit=2"
  "${STATION} leaderboard --recordings /nonexistent-store 2>&1; echo exit=$?")
station_cli_test(leaderboard_bad_format "--format: expected markdown or json, got 'xml'.*exit=2"
  "${STATION} leaderboard --format xml 2>&1; echo exit=$?")
station_cli_test(leaderboard_of_an_empty_store "## overall \\(0 comparisons\\)"
  "mkdir -p ${CLI_OUT}/empty-store && ${STATION} leaderboard --recordings ${CLI_OUT}/empty-store 2>&1")
station_cli_test(serve_eval_shards_alone "--eval-shards: only with --eval-slurm.*exit=2"
  "${STATION} serve --eval-shards 3 --port 0 --recordings ${CLI_OUT}/serve 2>&1; echo exit=$?")
station_cli_test(serve_bad_video "--video: expected hq or policy, got '4k'" "${STATION} serve --video 4k --port 0 2>&1")
station_cli_test(serve_bad_speed "--speed: expected a real-time factor" "${STATION} serve --speed fast 2>&1")
station_cli_test(serve_bad_autorun "--autorun: expected 'expert'" "${STATION} serve --autorun chaos 2>&1")
station_cli_test(serve_unknown_scene "scene 'atlantis'" "${STATION} serve --scene atlantis --port 0 --recordings ${CLI_OUT}/serve 2>&1")
station_cli_test(serve_missing_policy "--policy: checkpoint '/nonexistent.pt': no such file.*exit=2"
  "${STATION} serve --policy /nonexistent.pt --port 0 --recordings ${CLI_OUT}/serve 2>&1; echo exit=$?")
station_cli_test(serve_policy_not_a_checkpoint "--policy: checkpoint '.*not-a-checkpoint.pt': not a readable checkpoint.*exit=2"
  "mkdir -p ${CLI_OUT} && echo junk > ${CLI_OUT}/not-a-checkpoint.pt && ${STATION} serve --policy ${CLI_OUT}/not-a-checkpoint.pt --port 0 --recordings ${CLI_OUT}/serve 2>&1; echo exit=$?")
station_cli_test(dds_echo_unknown_topic "dds-echo: no station topic 'rt/nope' \\(topics: rt/joint_states, .*rt/gripper_command\\).*exit=2"
  "${STATION} dds-echo rt/nope --count 1 2>&1; echo exit=$?")
station_cli_test(dds_echo_needs_a_topic "dds-echo: needs a TOPIC.*exit=2" "${STATION} dds-echo --count 1 2>&1; echo exit=$?")
station_cli_test(dds_send_to_a_published_topic "the station publishes rt/joint_states; it reads rt/cmd_vel and rt/gripper_command.*exit=2"
  "${STATION} dds-send joint_states '{}' 2>&1; echo exit=$?")
station_cli_test(dds_send_bad_json "the sample is not JSON: {linear.*exit=2"
  "${STATION} dds-send rt/cmd_vel '{linear' 2>&1; echo exit=$?")
station_cli_test(dds_send_bad_field "rt/cmd_vel: 'linear.x' must be a finite number.*exit=2"
  "${STATION} dds-send rt/cmd_vel '{\"linear\": {\"x\": \"fast\"}}' --dds-domain 231 2>&1; echo exit=$?")
station_cli_test(dds_send_without_a_station "no reader of rt/gripper_command appeared.*exit=1"
  "${STATION} dds-send rt/gripper_command '{\"data\": 1}' --wait 0.3 --dds-domain 231 2>&1; echo exit=$?")
station_cli_test(dds_bad_domain "--dds-domain: 999 is outside \\[0, 232\\].*exit=2"
  "${STATION} dds-echo rt/joint_states --dds-domain 999 2>&1; echo exit=$?")
station_cli_test(dds_bad_interface "--dds-interface: expected an interface name .* got 'lo/><x'.*exit=2"
  "${STATION} dds-echo rt/joint_states --dds-interface 'lo/><x' 2>&1; echo exit=$?")
station_cli_test(serve_dds_flag_alone "--dds-domain: only with --dds.*exit=2"
  "${STATION} serve --dds-domain 3 --port 0 --recordings ${CLI_OUT}/serve 2>&1; echo exit=$?")
station_cli_test(bench_stream_prints_json "\"viewers_8\".*\"mean_fps\".*\"p95_ms\"" "${STATION} bench-stream --quick 2>/dev/null")
set_tests_properties(cli_bench_stream_prints_json PROPERTIES LABELS "station;slow" TIMEOUT 600)

# the episode store: index, replay and export what `station demos` recorded. Each test first
# records two episodes into $D, a folder of its own.
function(station_store_cli_test name expected)
  station_cli_test(${name} "${expected}" "D=${CLI_OUT}/store/${name} && rm -rf $D $D-out && ${STATION} demos --scene drawer --task close_drawer --episodes 2 --out $D >/dev/null 2>&1 && ${ARGN}")
endfunction()
station_store_cli_test(index_counts_episodes
  "opened: 0 indexed, 0 removed, 0 temporaries deleted, 0 unreadable.*drawer +close_drawer +expert +2 +100%.*2 episodes"
  "${STATION} index --recordings $D 2>&1")
station_store_cli_test(index_rebuild_reindexes_and_reports_unreadable
  "opened: 0 indexed.*1 unreadable.*bad.h5': not a readable HDF5 file.*rebuilt: 2 indexed, 0 removed.*2 episodes"
  "echo junk > $D/bad.h5 && ${STATION} index --recordings $D --rebuild 2>&1")
station_store_cli_test(replay_by_id_matches
  "replay [0-9T]+-drawer-close_drawer-s0: [0-9]+ steps, all [0-9]+ states match.*exit=0"
  "${STATION} replay $(basename $D/*-s0.h5 .h5) --recordings $D 2>&1; echo exit=$?")
station_store_cli_test(replay_by_path_matches
  "replay [0-9T]+-drawer-close_drawer-s1: [0-9]+ steps, all [0-9]+ states match.*exit=0"
  "${STATION} replay $D/*-s1.h5 2>&1; echo exit=$?")
station_store_cli_test(export_writes_dataset_and_manifest
  "exported 2 episodes \\([0-9]+ samples, 2 successful\\).*\"action_dim\": 7.*\"control_hz\": 5.0.*\"demo\": \"demo_1\".*files=dataset.h5 manifest.json"
  "${STATION} export --recordings $D --out $D-out --task close_drawer --success true 2>&1 && cat $D-out/manifest.json && echo files=$(ls $D-out)")
station_store_cli_test(export_no_match "no episodes in .* match --task nope.*exit=2"
  "${STATION} export --recordings $D --out $D-out --task nope 2>&1; echo exit=$?")
# the Bullet backend through the commands: its demos, rigid and cloth, replay bit for bit (the
# file names the engine, so the replay runs Bullet)
station_cli_test(demos_under_bullet_replay_under_bullet
  "replay [0-9T]+-drawer-open_drawer-s0: [0-9]+ steps, all [0-9]+ states match.*exit=0"
  "D=${CLI_OUT}/store/bullet && rm -rf $D && ${STATION} demos --scene drawer --task open_drawer --episodes 1 --no-frames --physics bullet --out $D >/dev/null 2>&1 && ${STATION} replay $D/*-s0.h5 2>&1; echo exit=$?")
station_cli_test(cloth_demos_under_bullet_replay_under_bullet
  "replay [0-9T]+-task_generalization-fold_cloth_corner_4_0-s0: [0-9]+ steps, all [0-9]+ states match.*exit=0"
  "D=${CLI_OUT}/store/bullet-cloth && rm -rf $D && ${STATION} demos --scene task_generalization --task fold_cloth_corner_4_0 --episodes 1 --no-frames --physics bullet --out $D >/dev/null 2>&1 && ${STATION} replay $D/*-s0.h5 2>&1; echo exit=$?")
station_cli_test(demos_bad_physics "--physics: expected mujoco or bullet, got 'physx'.*exit=2"
  "${STATION} demos --scene drawer --task open_drawer --episodes 1 --no-frames --physics physx --out ${CLI_OUT}/store/physx 2>&1; echo exit=$?")
station_cli_test(replay_unknown_id "episode 'nope': no file nope.h5 in .*exit=2"
  "${STATION} replay nope --recordings ${CLI_OUT} 2>&1; echo exit=$?")
station_cli_test(replay_garbage_file "episode file '.*garbage.h5': not a readable HDF5 file.*exit=2"
  "mkdir -p ${CLI_OUT}/garbage && echo junk > ${CLI_OUT}/garbage/garbage.h5 && ${STATION} replay ${CLI_OUT}/garbage/garbage.h5 2>&1; echo exit=$?")
station_cli_test(replay_needs_an_episode "replay: needs an EPISODE.*exit=2" "${STATION} replay 2>&1; echo exit=$?")
station_cli_test(export_bad_success "--success: expected true or false, got 'maybe'.*exit=2"
  "${STATION} export --recordings ${CLI_OUT} --out ${CLI_OUT}/x --success maybe 2>&1; echo exit=$?")
