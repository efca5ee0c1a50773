# Shared build settings and helpers for threadneedle targets.
include_guard(GLOBAL)

# Warnings for our own code (not for generated code).
add_library(tn_warnings INTERFACE)
target_compile_options(tn_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow=local -Wnon-virtual-dtor)
if(TN_WERROR)
  target_compile_options(tn_warnings INTERFACE -Werror)
endif()

add_library(tn_sanitize INTERFACE)
if(TN_SANITIZE)
  target_compile_options(tn_sanitize INTERFACE -fsanitize=${TN_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(tn_sanitize INTERFACE -fsanitize=${TN_SANITIZE})
endif()

# tn_add_library(<name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Creates target tn_<name> with alias tn::<name>; public headers in libs/<name>/include.
function(tn_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  if(ARG_SOURCES)
    add_library(tn_${name} STATIC ${ARG_SOURCES})
    target_include_directories(tn_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                            PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
    target_compile_features(tn_${name} PUBLIC cxx_std_20)
    target_link_libraries(tn_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS} tn_warnings tn_sanitize)
  else()
    add_library(tn_${name} INTERFACE)
    target_include_directories(tn_${name} INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
    target_compile_features(tn_${name} INTERFACE cxx_std_20)
    target_link_libraries(tn_${name} INTERFACE ${ARG_PUBLIC_DEPS})
  endif()
  add_library(tn::${name} ALIAS tn_${name})
endfunction()

# tn_add_executable(<name> SOURCES ... DEPS ...): a binary in build/bin.
function(tn_add_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_features(${name} PRIVATE cxx_std_20)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} tn_warnings tn_sanitize)
endfunction()

# tn_add_gtest(<name> SOURCES ... DEPS ... [LABELS ...] [TIMEOUT s]): a GoogleTest binary under ctest.
# Label "unit" marks tests that are also run under ASan/UBSan; "integration" ones start processes.
function(tn_add_gtest name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_features(${name} PRIVATE cxx_std_20)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main tn_warnings tn_sanitize)
  target_compile_definitions(${name} PRIVATE TN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             TN_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
  set_tests_properties(${name} PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT})
endfunction()

# tn_add_bench(<name> SOURCES ... DEPS ...): a Google Benchmark binary in build/bin (not run by ctest).
function(tn_add_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  if(NOT TN_BUILD_BENCHMARKS)
    return()
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_compile_features(${name} PRIVATE cxx_std_20)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark tn_warnings)
  target_compile_definitions(${name} PRIVATE TN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endfunction()
