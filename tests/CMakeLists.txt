# Test tiers (ARCHITECTURE.md): unit/ analytic and format tests, physics/ contact laws and
# invariances, regression/ small golden scenes, service/ real processes and sockets.
include(GoogleTest)
foreach(tier unit physics regression service)
  add_subdirectory(${tier})
endforeach()
