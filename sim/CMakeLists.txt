# sim: scenes, physics, controller, tasks, expert, off-screen rendering. Knows nothing of policy/station.
find_package(ZLIB REQUIRED)  # episode files compress their frames themselves
file(GLOB TRA_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cc)
add_library(tra_sim STATIC ${TRA_SIM_SOURCES})
target_include_directories(tra_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                   PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_options(tra_sim PRIVATE ${TRA_WARNINGS})
# Bullet's deformable solver headers (btReducedVector copies) trip GCC 12's maybe-uninitialized
set_source_files_properties(src/physics/bullet_physics.cc src/physics/bullet_cloth.cc PROPERTIES
                            COMPILE_OPTIONS -Wno-maybe-uninitialized)
target_compile_definitions(tra_sim PRIVATE TRA_SCENES_DIR="${TRA_SCENES_DIR}")
target_link_libraries(tra_sim
  PUBLIC mujoco::mujoco Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE OpenGL::EGL ${OpenCV_LIBS} Threads::Threads
          ${HDF5_C_LIBRARIES} ZLIB::ZLIB PkgConfig::BULLET)
target_include_directories(tra_sim SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS} ${HDF5_C_INCLUDE_DIRS})

# the episode file tests read the files back through HDF5's C API, as other tools do
file(GLOB TRA_SIM_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cc)
tra_gtests(SOURCES ${TRA_SIM_TESTS} LABEL sim
           LIBRARIES tra_sim ${OpenCV_LIBS} nlohmann_json::nlohmann_json ${HDF5_C_LIBRARIES}
           INCLUDES ${CMAKE_CURRENT_SOURCE_DIR}/src
           SYSTEM_INCLUDES ${OpenCV_INCLUDE_DIRS} ${HDF5_C_INCLUDE_DIRS})
