cmake_minimum_required(VERSION 3.22)
project(tra_station LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# strict warnings on our own code only; third-party headers come in as SYSTEM
set(TRA_WARNINGS -Wall -Wextra -Wshadow -Wnon-virtual-dtor -Wpedantic -Werror)

find_package(mujoco REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(OpenGL REQUIRED COMPONENTS EGL)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(nlohmann_json REQUIRED)
find_package(Threads REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(SQLite3 REQUIRED)
find_package(Boost 1.74 REQUIRED)
# HTTPS and WSS for `station serve --tls-cert/--tls-key` (Boost.Asio SSL)
find_package(OpenSSL REQUIRED)
# the Bullet backend (its CMake config is broken in Debian's package; pkg-config works)
find_package(PkgConfig REQUIRED)
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet)
# the DDS bridge: Cyclone's C library and idlc, which compiles station/dds/idl
find_package(CycloneDDS REQUIRED)

# the scenes folder every binary finds by default; overridable at run time with TRA_SCENES
set(TRA_SCENES_DIR "${CMAKE_CURRENT_SOURCE_DIR}/scenes")

enable_testing()
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
include(GoogleTest)

add_subdirectory(sim)
add_subdirectory(policy)
add_subdirectory(station)
add_subdirectory(web ${CMAKE_BINARY_DIR}/web-cmake)  # web/ builds the site into ${CMAKE_BINARY_DIR}/web
add_subdirectory(tests)

# the fuzz targets, built with clang in a tree of their own (fuzz/run.sh), 30 s each
add_test(NAME fuzz_bounded COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run.sh 30)
set_tests_properties(fuzz_bounded PROPERTIES LABELS "fuzz;slow" TIMEOUT 900
                     ENVIRONMENT "BUILD=${CMAKE_BINARY_DIR}/fuzz")
