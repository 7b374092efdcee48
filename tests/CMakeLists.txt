# Test tiers (ARCHITECTURE.md): unit/ analytic and format tests, physics/ contact laws and
# invariances, regression/ small golden scenes, service/ real processes and sockets.
include(GoogleTest)
foreach(tier unit physics regression service)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${tier}/CMakeLists.txt)
    add_subdirectory(${tier})
  endif()
endforeach()
