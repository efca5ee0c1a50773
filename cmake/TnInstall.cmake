# Install rules and the Debian package (CPack DEB) of threadneedle.
#
# Layout (the systemd units in config/systemd/ use exactly these paths):
#   /opt/threadneedle/bin/        tn, tn-driver, tn-mapper, tn-planner, tn-tracker, tn-make-certs
#                                 (scripts/make_certs.sh: DDS Security credentials)
#   /usr/bin/tn                   -> /opt/threadneedle/bin/tn
#   /etc/threadneedle/            the configs (config/ of the repository: *.yaml, dds/, missions/;
#                                 conffiles) and stack.env, the site overrides of all four units;
#                                 dds/security/ is made by the postinst (tn-make-certs), not shipped
#   /opt/threadneedle/config      -> /etc/threadneedle (the daemons run in /opt/threadneedle, so the
#                                 configs' relative paths such as config/missions/maze3.yaml resolve,
#                                 and the tools find config/dds/threadneedle.xml next to their binary)
#   /opt/threadneedle/data/worlds the vendored worlds (tn world office, SITL)
#   /lib/systemd/system/          tn-driver/-mapper/-planner/-tracker.service, tn-stack.target
#   /usr/share/doc/threadneedle/  README.md, docs/, copyright
# The install prefix is "/" (the paths are absolute on the target): `cmake --install build` as root
# installs what the package installs; DESTDIR=stage puts it under stage/ (tests/ops/package.sh).
#   cpack --config build/CPackConfig.cmake -G DEB     # -> threadneedle_<version>_<arch>.deb
include_guard(GLOBAL)

set(TN_PKG_DAEMONS tn-driver tn-mapper tn-planner tn-tracker)
foreach(t tn ${TN_PKG_DAEMONS})
  if(TARGET ${t})
    install(TARGETS ${t} RUNTIME DESTINATION opt/threadneedle/bin COMPONENT threadneedle)
  endif()
endforeach()

install(PROGRAMS ${PROJECT_SOURCE_DIR}/scripts/make_certs.sh DESTINATION opt/threadneedle/bin RENAME tn-make-certs
        COMPONENT threadneedle)

# Symlinks, made in the build tree and installed as links.
set(TN_PKG_LINKS ${CMAKE_BINARY_DIR}/pkg-links)
file(MAKE_DIRECTORY ${TN_PKG_LINKS}/usr-bin)
file(CREATE_LINK ../../opt/threadneedle/bin/tn ${TN_PKG_LINKS}/usr-bin/tn SYMBOLIC)
file(CREATE_LINK /etc/threadneedle ${TN_PKG_LINKS}/config SYMBOLIC)
install(FILES ${TN_PKG_LINKS}/usr-bin/tn DESTINATION usr/bin COMPONENT threadneedle)
install(FILES ${TN_PKG_LINKS}/config DESTINATION opt/threadneedle COMPONENT threadneedle)

# Configs: config/ without the units, plus the stack.env template.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/ DESTINATION etc/threadneedle COMPONENT threadneedle
        PATTERN systemd EXCLUDE)
install(FILES ${PROJECT_SOURCE_DIR}/packaging/stack.env DESTINATION etc/threadneedle COMPONENT threadneedle)
install(FILES ${PROJECT_SOURCE_DIR}/config/systemd/tn-driver.service ${PROJECT_SOURCE_DIR}/config/systemd/tn-mapper.service
              ${PROJECT_SOURCE_DIR}/config/systemd/tn-planner.service ${PROJECT_SOURCE_DIR}/config/systemd/tn-tracker.service
              ${PROJECT_SOURCE_DIR}/config/systemd/tn-stack.target
        DESTINATION lib/systemd/system COMPONENT threadneedle)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/data/worlds DESTINATION opt/threadneedle/data COMPONENT threadneedle)
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/packaging/copyright
        DESTINATION usr/share/doc/threadneedle COMPONENT threadneedle)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION usr/share/doc/threadneedle/docs COMPONENT threadneedle)

# Every file under /etc/threadneedle is a conffile (dpkg keeps local edits on upgrade).
file(GLOB_RECURSE TN_PKG_CONFIGS CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}/config ${PROJECT_SOURCE_DIR}/config/*)
list(FILTER TN_PKG_CONFIGS EXCLUDE REGEX "^systemd/")
list(APPEND TN_PKG_CONFIGS stack.env)
list(SORT TN_PKG_CONFIGS)
list(TRANSFORM TN_PKG_CONFIGS PREPEND /etc/threadneedle/)
list(JOIN TN_PKG_CONFIGS "\n" TN_PKG_CONFFILES)
file(WRITE ${CMAKE_BINARY_DIR}/pkg-control/conffiles "${TN_PKG_CONFFILES}\n")
foreach(script postinst prerm postrm)
  configure_file(${PROJECT_SOURCE_DIR}/packaging/deb/${script} ${CMAKE_BINARY_DIR}/pkg-control/${script} COPYONLY
                 FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
endforeach()

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME threadneedle)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_VENDOR "threadneedle")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "ROS-free quadrotor flight stack for whole-body planning through narrow gaps")
set(CPACK_PACKAGE_DESCRIPTION
    "Four daemons (tn-driver, tn-mapper, tn-planner, tn-tracker) over Fast DDS, the tn tool, hardened
systemd units (tn-stack.target) and their configs in /etc/threadneedle.")
set(CPACK_PACKAGING_INSTALL_PREFIX /)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "threadneedle maintainers <maintainers@users.noreply.threadneedle.example>")
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
# Shared-library dependencies from dpkg-shlibdeps (libfastrtps2.9, libyaml-cpp0.7, libsystemd0, ...),
# plus what the package runs without linking it: `fastdds shm clean` (the units' ExecStopPost),
# adduser (postinst) and openssl (tn-make-certs, run by the postinst).
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "fastdds-tools, adduser, openssl")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${CMAKE_BINARY_DIR}/pkg-control/conffiles ${CMAKE_BINARY_DIR}/pkg-control/postinst
                                       ${CMAKE_BINARY_DIR}/pkg-control/prerm ${CMAKE_BINARY_DIR}/pkg-control/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
