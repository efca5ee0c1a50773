# Thin executables: the `tn` tool and the four daemons. All logic lives in libs/.
foreach(app tn tn-driver tn-mapper tn-planner tn-tracker)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${app}/CMakeLists.txt)
    add_subdirectory(${app})
  endif()
endforeach()
