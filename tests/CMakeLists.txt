# tests that span folders: what the `station` binary writes, read back through the sim library
add_executable(demo_replay_test demo_replay_test.cc)
target_compile_options(demo_replay_test PRIVATE ${TRA_WARNINGS})
target_link_libraries(demo_replay_test PRIVATE tra_sim GTest::gtest_main)
target_compile_definitions(demo_replay_test PRIVATE STATION_BINARY="$<TARGET_FILE:station>")
add_dependencies(demo_replay_test station)
gtest_discover_tests(demo_replay_test PROPERTIES LABELS "station")
