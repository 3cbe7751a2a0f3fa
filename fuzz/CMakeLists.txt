# libFuzzer targets for what a client or a server sends the station: HTTP requests (parsed by
# Beast, then the station's target, range, static-path, Host/Origin and token checks, with every
# error answer serialised), WebSocket commands (the server's sorting and the session's field
# checks, with every error event serialised), policy-serve requests (its guards and the JSON
# body's fields, json_numpy arrays included) and remote policies' answers (the action, numbers
# and images the station reads from them). A project of its own, built with clang (run.sh
# configures it), from the station's sources that need no simulation or torch.
cmake_minimum_required(VERSION 3.25)
project(tra_fuzz CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json REQUIRED)

set(STATION ${CMAKE_CURRENT_SOURCE_DIR}/../station)
set(SIM_INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../sim/include)
set(FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1)

foreach(target http_request_fuzz ws_command_fuzz policy_serve_request_fuzz remote_answer_fuzz)
  add_executable(${target} ${target}.cc)
  target_include_directories(${target} PRIVATE ${STATION} ${SIM_INCLUDE})
  target_include_directories(${target} SYSTEM PRIVATE ${Boost_INCLUDE_DIRS})
  target_compile_definitions(${target} PRIVATE BOOST_BEAST_USE_STD_STRING_VIEW)
  target_compile_options(${target} PRIVATE ${FUZZ_FLAGS})
  target_link_options(${target} PRIVATE ${FUZZ_FLAGS})
  target_link_libraries(${target} PRIVATE nlohmann_json::nlohmann_json)
endforeach()
target_sources(http_request_fuzz PRIVATE ${STATION}/net/http_target.cc ${STATION}/net/request_guard.cc ${STATION}/base/utf8.cc)
target_sources(ws_command_fuzz PRIVATE ${STATION}/live/ws_command.cc ${STATION}/net/request_guard.cc ${STATION}/base/utf8.cc)
target_sources(policy_serve_request_fuzz PRIVATE ${STATION}/net/http_target.cc ${STATION}/net/request_guard.cc
               ${STATION}/net/connection_limits.cc ${STATION}/policies/remote_protocol.cc ${STATION}/base/utf8.cc)
target_sources(remote_answer_fuzz PRIVATE ${STATION}/policies/remote_protocol.cc ${STATION}/base/utf8.cc)
