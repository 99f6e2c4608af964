# Debian package `plumb` (cpack -G DEB), for the architecture being built: amd64 natively, arm64
# from the cross build (cmake/aarch64-linux-gnu.cmake). scripts/package.sh configures with
# -DCMAKE_INSTALL_PREFIX=/usr (so the configs land in /etc/plumb and the unit says /usr/bin) and
# runs cpack; packaging/README.md says what goes where.
include(GNUInstallDirs)

install(FILES ${CMAKE_CURRENT_LIST_DIR}/copyright DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})

# Debian's architecture name for the target processor (not the build machine's).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  set(PLUMB_DEB_ARCH arm64)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(PLUMB_DEB_ARCH amd64)
else()
  set(PLUMB_DEB_ARCH ${CMAKE_SYSTEM_PROCESSOR})
endif()

# Every file installed under /etc/plumb is a conffile: dpkg keeps an administrator's edits over
# upgrades and removes the files only on purge. The list is the config tree service/ installs;
# packaging/package_install_test.sh checks that it matches the package's /etc/plumb exactly.
file(GLOB PLUMB_PKG_CONF RELATIVE ${PROJECT_SOURCE_DIR}/config CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/config/*.yaml)
list(APPEND PLUMB_PKG_CONF cyclonedds-loopback.xml base/estimator.yaml rigs/vlp16.yaml
  rigs/os1-64.yaml rigs/avia.yaml)
list(SORT PLUMB_PKG_CONF)
set(PLUMB_CONFFILES "")
foreach(f ${PLUMB_PKG_CONF})
  string(APPEND PLUMB_CONFFILES "${CMAKE_INSTALL_FULL_SYSCONFDIR}/plumb/${f}\n")
endforeach()
set(PLUMB_DEB_CONTROL ${PROJECT_BINARY_DIR}/packaging/deb)
file(WRITE ${PLUMB_DEB_CONTROL}/conffiles "${PLUMB_CONFFILES}")
# The maintainer scripts must be executable inside the package.
foreach(s postinst prerm postrm)
  file(COPY ${CMAKE_CURRENT_LIST_DIR}/debian/${s} DESTINATION ${PLUMB_DEB_CONTROL}
    FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ
    WORLD_EXECUTE)
endforeach()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_LIST_DIR}/debian/postinst ${CMAKE_CURRENT_LIST_DIR}/debian/prerm
  ${CMAKE_CURRENT_LIST_DIR}/debian/postrm)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME plumb)
set(CPACK_PACKAGE_VENDOR plumb)
set(CPACK_PACKAGE_CONTACT "plumb maintainers <plumb@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "LiDAR-inertial odometry daemon (plumbd) and study tool (plumb)")
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
  "plumbd estimates a vehicle's pose from a LiDAR and an IMU with an iterated error-state\n\
Kalman filter and publishes it over DDS (ROS 2 wire types); it runs as the systemd service\n\
plumbd.service under the system user plumb. plumb simulates, replays and scores bags.")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # plumb_VERSION_ARCH.deb
set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${PLUMB_DEB_ARCH})
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "file:///usr/share/doc/plumb/README.md")
# Depends from the ELF files' NEEDED entries (dpkg-shlibdeps). For arm64 it looks the libraries
# up in /usr/lib/aarch64-linux-gnu: scripts/package.sh sets DEB_HOST_ARCH=arm64 for it.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS OFF)
# The system user comes from lib/sysusers.d/plumb.conf (systemd-sysusers) or useradd (passwd,
# essential), so no extra dependency; systemd is what runs the unit.
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS systemd)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
  ${PLUMB_DEB_CONTROL}/conffiles ${PLUMB_DEB_CONTROL}/postinst ${PLUMB_DEB_CONTROL}/prerm
  ${PLUMB_DEB_CONTROL}/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
# Release binaries without their symbol tables (CMAKE_STRIP: the target's strip when cross).
set(CPACK_STRIP_FILES ON)
# Only what `cmake --install` puts in place; no test or benchmark binaries are installed.
include(CPack)

# The install/upgrade/purge test of the amd64 package in a clean Debian root (root needed; it
# fails with a message without root or without the cached root of scripts/setup_deb_root.sh).
if(PLUMB_BUILD_TESTS AND NOT CMAKE_CROSSCOMPILING)
  set(PLUMB_DEB_ROOT_CACHE "/var/cache/plumb/deb_root" CACHE PATH
    "folder with root.tar, the clean Debian root of scripts/setup_deb_root.sh")
  # A build with prefix /usr (CI's build-test) packs its own plumbd and plumb; any other prefix
  # gets a package build of its own in BUILD/package-amd64 (a second build of the libraries).
  if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
    set(PLUMB_PKG_BUILD ${PROJECT_BINARY_DIR})
  else()
    set(PLUMB_PKG_BUILD ${PROJECT_BINARY_DIR}/package-amd64)
  endif()
  add_test(NAME package_install_amd64
    COMMAND ${PROJECT_SOURCE_DIR}/packaging/package_install_test.sh
      --build ${PLUMB_PKG_BUILD} --root-tar ${PLUMB_DEB_ROOT_CACHE}/root.tar)
  # It builds the package (scripts/package.sh) and mounts inside a private mount namespace.
  set_tests_properties(package_install_amd64 PROPERTIES RUN_SERIAL TRUE TIMEOUT 1500
    LABELS package)
endif()
