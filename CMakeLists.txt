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

# One gtest binary per test source, named after the file, its tests labelled LABEL, or `slow`
# for a *_slow_test.cc. LIBRARIES link (with gtest_main), INCLUDES and SYSTEM_INCLUDES are private
# include folders, DEFINITIONS compile definitions, DEPENDS targets built first (the binaries a
# test runs).
function(tra_gtests)
  cmake_parse_arguments(T "" "LABEL" "SOURCES;LIBRARIES;INCLUDES;SYSTEM_INCLUDES;DEFINITIONS;DEPENDS" ${ARGN})
  foreach(test_source ${T_SOURCES})
    get_filename_component(test_name ${test_source} NAME_WE)
    add_executable(${test_name} ${test_source})
    target_compile_options(${test_name} PRIVATE ${TRA_WARNINGS})
    target_include_directories(${test_name} PRIVATE ${T_INCLUDES})
    target_include_directories(${test_name} SYSTEM PRIVATE ${T_SYSTEM_INCLUDES})
    target_compile_definitions(${test_name} PRIVATE ${T_DEFINITIONS})
    target_link_libraries(${test_name} PRIVATE ${T_LIBRARIES} GTest::gtest_main)
    if(T_DEPENDS)
      add_dependencies(${test_name} ${T_DEPENDS})
    endif()
    # one label: gtest_discover_tests passes a list on as separate words, so a second would be
    # lost (`make check` leaves out `slow`; `ctest -L sim` runs sim's fast tests)
    if(test_name MATCHES "_slow_test$")
      set(test_labels slow)
    else()
      set(test_labels ${T_LABEL})
    endif()
    gtest_discover_tests(${test_name} PROPERTIES LABELS "${test_labels}" DISCOVERY_TIMEOUT 60)
  endforeach()
endfunction()

add_subdirectory(sim)
add_subdirectory(policy)
add_subdirectory(station)
add_subdirectory(web ${CMAKE_BINARY_DIR}/web-cmake)  # web/ builds the site into ${CMAKE_BINARY_DIR}/web
add_subdirectory(tests)

# the fuzz targets, built with clang in a tree of their own (fuzz/run.sh), 30 s each
add_test(NAME fuzz_bounded COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run.sh 15)
set_tests_properties(fuzz_bounded PROPERTIES LABELS "fuzz;slow" TIMEOUT 900
                     ENVIRONMENT "BUILD=${CMAKE_BINARY_DIR}/fuzz")
