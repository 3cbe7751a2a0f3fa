# libFuzzer targets for what a client sends the station: HTTP requests (parsed by Beast, then
# the station's target, range, static-path and Host/Origin checks) and WebSocket commands (the
# server's sorting and the session's field checks). A project of its own, built with clang
# (run.sh configures it), from the station's sources that need no simulation or torch.
cmake_minimum_required(VERSION 3.25)
project(tra_fuzz CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json REQUIRED)

set(STATION ${CMAKE_CURRENT_SOURCE_DIR}/../station)
set(SIM_INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../sim/include)
set(FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1)

foreach(target http_request_fuzz ws_command_fuzz)
  add_executable(${target} ${target}.cc)
  target_include_directories(${target} PRIVATE ${STATION} ${SIM_INCLUDE})
  target_include_directories(${target} SYSTEM PRIVATE ${Boost_INCLUDE_DIRS})
  target_compile_definitions(${target} PRIVATE BOOST_BEAST_USE_STD_STRING_VIEW)
  target_compile_options(${target} PRIVATE ${FUZZ_FLAGS})
  target_link_options(${target} PRIVATE ${FUZZ_FLAGS})
  target_link_libraries(${target} PRIVATE nlohmann_json::nlohmann_json)
endforeach()
target_sources(http_request_fuzz PRIVATE ${STATION}/http_target.cc ${STATION}/request_guard.cc)
target_sources(ws_command_fuzz PRIVATE ${STATION}/ws_command.cc)
