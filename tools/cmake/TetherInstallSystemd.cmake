# Run by `cmake --install` (install(SCRIPT) in the top CMakeLists.txt): the systemd unit
# tether-ros1.service configured with the prefix being installed into, and its environment file.
# The environment file goes to <prefix>/etc/tether (/etc/tether for the prefix /usr) and is kept
# when it is there already: it holds the administrator's settings.
set(prefix "${CMAKE_INSTALL_PREFIX}")
if(prefix STREQUAL "/usr")
  set(etc_dir "/etc/tether")
else()
  set(etc_dir "${prefix}/etc/tether")
endif()
if(IS_ABSOLUTE "${TETHER_SYSTEMD_UNIT_DIR}")
  set(unit_dir "${TETHER_SYSTEMD_UNIT_DIR}")
else()
  set(unit_dir "${prefix}/${TETHER_SYSTEMD_UNIT_DIR}")
endif()
# What the unit's @...@ name.
set(CMAKE_INSTALL_FULL_BINDIR "${prefix}/${TETHER_BINDIR}")
set(TETHER_SYSTEMD_UNIT_DIR_FULL "${unit_dir}")
set(TETHER_ENV_FILE_FULL "${etc_dir}/tether-ros1.env")
configure_file("${TETHER_SOURCE_DIR}/config/tether-ros1.service.in" "${TETHER_BINARY_DIR}/systemd/tether-ros1.service" @ONLY)
file(INSTALL DESTINATION "${unit_dir}" TYPE FILE FILES "${TETHER_BINARY_DIR}/systemd/tether-ros1.service")
if(EXISTS "$ENV{DESTDIR}${etc_dir}/tether-ros1.env")
  message(STATUS "Kept: $ENV{DESTDIR}${etc_dir}/tether-ros1.env (the administrator's settings)")
else()
  file(INSTALL DESTINATION "${etc_dir}" TYPE FILE FILES "${TETHER_SOURCE_DIR}/config/tether-ros1.env")
endif()
