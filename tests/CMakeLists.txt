# tests that span folders: what the `station` binary writes, read back through the sim library
tra_gtests(SOURCES demo_replay_test.cc LABEL station LIBRARIES tra_sim DEPENDS station
           INCLUDES ${PROJECT_SOURCE_DIR}/station DEFINITIONS STATION_BINARY="$<TARGET_FILE:station>")

# the rooms' includes run down tests/layout/rooms.map, and a planted one that runs up is caught
add_test(NAME include_map COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/layout/check_includes.sh)
add_test(NAME include_map_catches_planted COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/layout/planted_include_test.sh)
set_tests_properties(include_map include_map_catches_planted PROPERTIES LABELS "layout")
