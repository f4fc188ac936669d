# Install rules and the Debian package (`cmake --build build --target package`, CPack DEB):
#   /usr/bin/sprayplan
#   /usr/bin/sprayplan-cyclone-client                    where Cyclone DDS was found (cyclone/)
#   /etc/sprayplan/{localhost,lan,discovery-server}.xml   DDS profiles (conffiles)
#   /usr/lib/systemd/system/*.service                    every unit in deploy/systemd
#   /usr/share/man/man1/sprayplan.1.gz                   generated from --help by help2man
#   /usr/bin/sprayplan-make-pki                          deploy/security/make-pki.sh: a cell's DDS-Security PKI
#   /usr/share/bash-completion/completions/sprayplan
#   /usr/share/doc/sprayplan/{README.md,deploy-README.md,security.md,copyright}
# The package's dependencies come from dpkg-shlibdeps (the libraries the binary links) plus
# what the units and EGL need at run time. deploy/README.md describes the install.
include(GNUInstallDirs)

install(TARGETS sprayplan RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The second vendor's job client: a plant's own Cyclone DDS program can start from it. Its
# library (libddsc) comes into Depends through dpkg-shlibdeps.
if(SPRAYPLAN_HAVE_CYCLONE)
  install(TARGETS sprayplan-cyclone-client RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
file(GLOB SPRAYPLAN_PROFILES ${PROJECT_SOURCE_DIR}/deploy/profiles/*.xml)
install(FILES ${SPRAYPLAN_PROFILES} DESTINATION /etc/sprayplan)
file(GLOB SPRAYPLAN_UNITS ${PROJECT_SOURCE_DIR}/deploy/systemd/*.service)
install(FILES ${SPRAYPLAN_UNITS} DESTINATION lib/systemd/system)
install(FILES ${PROJECT_SOURCE_DIR}/deploy/bash-completion/sprayplan
        DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions)
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES ${PROJECT_SOURCE_DIR}/deploy/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} RENAME deploy-README.md)
install(FILES ${PROJECT_SOURCE_DIR}/deploy/debian/copyright DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(PROGRAMS ${PROJECT_SOURCE_DIR}/deploy/security/make-pki.sh DESTINATION ${CMAKE_INSTALL_BINDIR}
        RENAME sprayplan-make-pki)
install(FILES ${PROJECT_SOURCE_DIR}/docs/security.md DESTINATION ${CMAKE_INSTALL_DOCDIR})

# The man page, from the binary's own --help (help2man, a Debian package): it cannot drift
# from the options. Without help2man the build says so and the package has no man page.
find_program(HELP2MAN help2man)
find_program(GZIP gzip)
if(HELP2MAN AND GZIP)
  set(SPRAYPLAN_MAN ${PROJECT_BINARY_DIR}/man/sprayplan.1)
  add_custom_command(
    OUTPUT ${SPRAYPLAN_MAN}.gz
    COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/man
    COMMAND ${PROJECT_SOURCE_DIR}/deploy/debian/man_subcommands.sh $<TARGET_FILE:sprayplan>
            ${PROJECT_BINARY_DIR}/man/subcommands.h2m
    COMMAND ${HELP2MAN} --no-info --no-discard-stderr --section=1 --locale=C.UTF-8
            --name=${PROJECT_DESCRIPTION}
            --version-string=${PROJECT_VERSION}
            --include=${PROJECT_SOURCE_DIR}/deploy/debian/sprayplan.h2m
            --include=${PROJECT_BINARY_DIR}/man/subcommands.h2m
            --output=${SPRAYPLAN_MAN} $<TARGET_FILE:sprayplan>
    COMMAND ${GZIP} -9nf ${SPRAYPLAN_MAN}
    DEPENDS sprayplan ${PROJECT_SOURCE_DIR}/deploy/debian/sprayplan.h2m
            ${PROJECT_SOURCE_DIR}/deploy/debian/man_subcommands.sh
    COMMENT "man page from sprayplan --help (help2man)"
    VERBATIM)
  add_custom_target(sprayplan_man ALL DEPENDS ${SPRAYPLAN_MAN}.gz)
  install(FILES ${SPRAYPLAN_MAN}.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
else()
  message(WARNING "help2man or gzip not found: no man page (deploy/install-deps.sh installs help2man)")
endif()

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME sprayplan)
set(CPACK_PACKAGE_VENDOR "sprayplan project")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_DESCRIPTION
    "Plans spray gun configuration covers (gun positions, distances, times) for coating cells, locally or over Fast DDS workers on cell PCs; writes guns.csv, report.json, report.html and a coating map.")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "sprayplan maintainers <sprayplan@localhost>")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# fastdds: the units' shared-memory clean-up; Mesa's EGL and llvmpipe: --visibility egl and the
# report's pictures on PCs without a GPU driver; adduser: the postinst's system user.
# openssl: sprayplan-make-pki builds the PKI with its command line.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "fastdds-tools, libegl-mesa0, libgl1-mesa-dri, adduser, openssl")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "chromium | firefox-esr, meshlab | f3d")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${PROJECT_SOURCE_DIR}/deploy/debian/conffiles ${PROJECT_SOURCE_DIR}/deploy/debian/postinst)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
