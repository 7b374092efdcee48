# Run by `cmake --install` (install(SCRIPT) in the top-level CMakeLists.txt), so the
# --prefix and DESTDIR given at install time are honoured. Installs
#   PREFIX/lib/systemd/system/powdemd.service, powdem-worker@.service: every /usr/local/ in
#     them becomes PREFIX/ (ExecStart=PREFIX/bin/...); /usr/local/lib/systemd/system is on
#     systemd's search path, for another prefix link or copy them to /etc/systemd/system;
#   PREFIX/share/powdem/powdem.env: copy it to /etc/powdem/powdem.env and edit;
#   PREFIX/share/doc/powdem/DEPLOY.md.
set(_units_src "${CMAKE_CURRENT_LIST_DIR}")
# POWDEM_UNITS_STAGE: a scratch folder in the build tree, set by the install(CODE) line.
set(_stage "${POWDEM_UNITS_STAGE}")
if(NOT _stage)
  message(FATAL_ERROR "install-units.cmake: POWDEM_UNITS_STAGE not set")
endif()
file(MAKE_DIRECTORY "${_stage}")
foreach(_unit powdemd.service powdem-worker@.service)
  file(READ "${_units_src}/${_unit}" _text)
  # The sources name the default prefix; any other --prefix is written in its place.
  string(REPLACE "/usr/local/" "${CMAKE_INSTALL_PREFIX}/" _text "${_text}")
  file(WRITE "${_stage}/${_unit}" "${_text}")
endforeach()
file(INSTALL DESTINATION "${CMAKE_INSTALL_PREFIX}/lib/systemd/system" TYPE FILE PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ
     FILES "${_stage}/powdemd.service" "${_stage}/powdem-worker@.service")
file(INSTALL DESTINATION "${CMAKE_INSTALL_PREFIX}/share/powdem" TYPE FILE PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ
     FILES "${_units_src}/powdem.env")
file(INSTALL DESTINATION "${CMAKE_INSTALL_PREFIX}/share/doc/powdem" TYPE FILE PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ
     FILES "${_units_src}/../../docs/DEPLOY.md")
file(REMOVE_RECURSE "${_stage}")
