# tests that span folders: what the `station` binary writes, read back through the sim library
tra_gtests(SOURCES demo_replay_test.cc LABEL station LIBRARIES tra_sim DEPENDS station
           INCLUDES ${PROJECT_SOURCE_DIR}/station DEFINITIONS STATION_BINARY="$<TARGET_FILE:station>")
