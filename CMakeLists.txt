# threadneedle: a ROS-free quadrotor flight stack for whole-body (SE(3)) planning through narrow gaps.
cmake_minimum_required(VERSION 3.22)
# PCL's io component pulls VTK, which looks for MPI::MPI_C: the C language must be enabled.
project(threadneedle VERSION 0.1.0 LANGUAGES C CXX)

# Installs go to absolute places on the target (/opt/threadneedle, /etc/threadneedle, /lib/systemd):
# the prefix is "/" unless given (cmake/TnInstall.cmake).
if(CMAKE_INSTALL_PREFIX_INITIALIZED_TO_DEFAULT)
  set(CMAKE_INSTALL_PREFIX / CACHE PATH "Install prefix" FORCE)
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TN_WERROR "Treat compiler warnings as errors" OFF)
option(TN_BUILD_TESTS "Build the GoogleTest unit and integration tests" ON)
option(TN_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
set(TN_SANITIZE "" CACHE STRING "Comma-separated sanitizers, e.g. address,undefined")

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(TnHelpers)

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(PCL 1.10 REQUIRED COMPONENTS common io)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD IMPORTED_TARGET libsystemd)
if(TN_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
endif()
if(TN_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# Libraries, in dependency order. Only libs/transport and idl/ may see Fast DDS; only libs/mapio PCL.
set(TN_LIBS core geometry record map mapper mapio search corridor trajectory optim verify planner sim control transport node sitl)
# Developers may leave libraries out of a build (e.g. -DTN_EXCLUDE="sim;control") while they are
# being written; the daemons and tests that need them are then skipped too.
set(TN_EXCLUDE "" CACHE STRING "Libraries (and their tests) to leave out of this build")
foreach(lib IN LISTS TN_LIBS)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/libs/${lib}/CMakeLists.txt AND NOT lib IN_LIST TN_EXCLUDE)
    add_subdirectory(libs/${lib})
  endif()
endforeach()
add_subdirectory(idl)
add_subdirectory(apps)
include(TnInstall)  # install() rules and the Debian package (CPack)
if(TN_BUILD_TESTS)
  add_subdirectory(tests)
endif()
