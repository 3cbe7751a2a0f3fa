# sim: scenes, physics, controller, tasks, expert, off-screen rendering. Knows nothing of policy/station.
find_package(ZLIB REQUIRED)  # episode files compress their frames themselves
file(GLOB TRA_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(tra_sim STATIC ${TRA_SIM_SOURCES})
target_include_directories(tra_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                   PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_options(tra_sim PRIVATE ${TRA_WARNINGS})
# Bullet's deformable solver headers (btReducedVector copies) trip GCC 12's maybe-uninitialized
set_source_files_properties(src/bullet_physics.cc src/bullet_cloth.cc PROPERTIES
                            COMPILE_OPTIONS -Wno-maybe-uninitialized)
target_compile_definitions(tra_sim PRIVATE TRA_SCENES_DIR="${TRA_SCENES_DIR}")
target_link_libraries(tra_sim
  PUBLIC mujoco::mujoco Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE OpenGL::EGL ${OpenCV_LIBS} Threads::Threads
          ${HDF5_C_LIBRARIES} ZLIB::ZLIB PkgConfig::BULLET)
target_include_directories(tra_sim SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS} ${HDF5_C_INCLUDE_DIRS})

# one gtest binary per sim/test/*_test.cc; files named *_slow_test.cc carry the `slow` label
file(GLOB TRA_SIM_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cc)
foreach(test_source ${TRA_SIM_TESTS})
  get_filename_component(test_name ${test_source} NAME_WE)
  add_executable(${test_name} ${test_source})
  target_compile_options(${test_name} PRIVATE ${TRA_WARNINGS})
  target_include_directories(${test_name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  # HDF5 too: the episode file tests read the files back through the C API as other tools do
  target_include_directories(${test_name} SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS} ${HDF5_C_INCLUDE_DIRS})
  target_link_libraries(${test_name} PRIVATE tra_sim GTest::gtest_main ${OpenCV_LIBS}
                                             nlohmann_json::nlohmann_json ${HDF5_C_LIBRARIES})
  if(test_name MATCHES "_slow_test$")
    set(test_labels "slow;sim")
  else()
    set(test_labels "sim")
  endif()
  gtest_discover_tests(${test_name} PROPERTIES LABELS "${test_labels}" DISCOVERY_TIMEOUT 60)
endforeach()
