# policy: datasets, encoders, TRA and its baselines, trainer, inference. The only folder that
# includes torch; its public headers (include/policy) do not, so nothing else pays for it.
find_package(Torch REQUIRED)
file(GLOB_RECURSE TRA_POLICY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(tra_policy STATIC ${TRA_POLICY_SOURCES})
target_include_directories(tra_policy PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                      PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# torch's headers warn under -Wshadow and -Wpedantic; ours stay strict
target_compile_options(tra_policy PRIVATE ${TRA_WARNINGS})
target_link_libraries(tra_policy PUBLIC tra_sim nlohmann_json::nlohmann_json
                                 PRIVATE ${TORCH_LIBRARIES})
target_include_directories(tra_policy SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})

# one gtest binary per test/*_test.cc; *_slow_test.cc carry the `slow` label
file(GLOB TRA_POLICY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cc)
foreach(test_source ${TRA_POLICY_TESTS})
  get_filename_component(test_name ${test_source} NAME_WE)
  add_executable(${test_name} ${test_source})
  target_compile_options(${test_name} PRIVATE ${TRA_WARNINGS})
  target_include_directories(${test_name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_include_directories(${test_name} SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
  target_link_libraries(${test_name} PRIVATE tra_policy GTest::gtest_main ${TORCH_LIBRARIES})
  if(test_name MATCHES "_slow_test$")
    set(test_labels "slow;policy")
  else()
    set(test_labels "policy")
  endif()
  gtest_discover_tests(${test_name} PROPERTIES LABELS "${test_labels}" DISCOVERY_TIMEOUT 60)
endforeach()
