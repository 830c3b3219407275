# Installation and Debian packages (CPack), one per deployable:
#   vvs-controller  the RT box: servo-controller and its tools, /etc/vvs config
#                   and robot, the systemd unit; depends only on what they link;
#   vvs-vision      the GPU PC: vision-server, calibration and tracking tools,
#                   /etc/vvs config, part models and an example calibration;
#   vvs-tools       hardware tools and simulators for hardware-in-the-loop tests.
# `cmake --build build --target package` writes build/vvs-*_VERSION_ARCH.deb.
include(GNUInstallDirs)

set(VVS_SHARE ${CMAKE_INSTALL_DATADIR}/vvs)
set(VVS_UNITS lib/systemd/system)
set(VVS_PACKAGING ${PROJECT_SOURCE_DIR}/bringup/packaging)

# Installs the targets that exist in this configuration (controller-only builds
# have no host targets).
function(vvs_install_programs component)
  foreach(t IN LISTS ARGN)
    if(TARGET ${t})
      install(TARGETS ${t} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT ${component})
    endif()
  endforeach()
endfunction()

# The example configuration with its paths made the installed ones: the
# packaged file is the example the tests check, not a second copy to keep.
function(vvs_packaged_config in out)
  file(READ ${in} text)
  set(i 2)
  while(i LESS ARGC)
    math(EXPR j "${i} + 1")
    # An example edited so that a pattern no longer matches must not ship its
    # development paths unnoticed.
    string(FIND "${text}" "${ARGV${i}}" at)
    if(at EQUAL -1)
      message(FATAL_ERROR "${in}: no '${ARGV${i}}' to replace for the package")
    endif()
    string(REPLACE "${ARGV${i}}" "${ARGV${j}}" text "${text}")
    math(EXPR i "${i} + 2")
  endwhile()
  file(WRITE ${out} "${text}")
endfunction()

set(gen ${PROJECT_BINARY_DIR}/packaging)

# --- vvs-controller
vvs_install_programs(controller servo-controller vvs-keygen vvs-kin vvs-otg-trace vvs-candump)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/bringup/rt-check DESTINATION ${CMAKE_INSTALL_BINDIR}
        RENAME vvs-rt-check COMPONENT controller)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/bringup/can-setup DESTINATION ${CMAKE_INSTALL_BINDIR}
        RENAME vvs-can-setup COMPONENT controller)
vvs_packaged_config(${PROJECT_SOURCE_DIR}/bringup/config/servo-controller.yaml
  ${gen}/servo-controller.yaml
  "(example for the simulated cell on one machine)" "(installed by vvs-controller; edit for the cell)"
  "robot: ../../hw/models/robots/iiwa14.yaml  # .yaml (DH) or .urdf; relative to this file"
  "robot: robots/iiwa14.yaml  # .yaml (DH) or .urdf; relative to this file"
  "socketcand://127.0.0.1:29536/can0   # or socketcan:can0 on a CAN interface"
  "socketcan:can0   # or socketcand://HOST:PORT/can0 (fakecan-hub, HIL)"
  "socketcand://127.0.0.1:29536/can1" "socketcan:can1"
  "  mode: paper                 # paper:" "  mode: project               # paper:")
install(FILES ${gen}/servo-controller.yaml DESTINATION /etc/vvs
        COMPONENT controller)
install(FILES ${PROJECT_SOURCE_DIR}/hw/models/robots/iiwa14.yaml
        DESTINATION /etc/vvs/robots COMPONENT controller)
install(FILES ${PROJECT_SOURCE_DIR}/bringup/systemd/servo-controller.service
        DESTINATION ${VVS_UNITS} COMPONENT controller)
install(FILES ${PROJECT_SOURCE_DIR}/docs/operator-guide.md ${PROJECT_SOURCE_DIR}/docs/protocol.md
        DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/vvs-controller COMPONENT controller)

# The host packages need the host build (the RT box's controller-only build
# packages the controller alone).
if(VVS_BUILD_HOST)
# --- vvs-vision
vvs_install_programs(vision vision-server vvs-calibrate vvs-track vvs-render vvs-gl-info vvs-synth)
vvs_packaged_config(${PROJECT_SOURCE_DIR}/bringup/config/vision-server-cameras.yaml
  ${gen}/vision-server.yaml
  "calibration: ../../hw/models/cameras/paper-stereo.yaml  # stereo calibration (vvs-calibrate stereo)"
  "calibration: /usr/share/vvs/cameras/paper-stereo.yaml  # yours: vvs-calibrate stereo"
  "../../hw/models/parts/" "/usr/share/vvs/parts/"
  # What the run writes goes to the unit's state directory (/etc is read-only to it).
  "taught_pose: taught.yaml" "taught_pose: /var/lib/vvs/taught.yaml"
  "frames_csv: frames.csv" "frames_csv: /var/lib/vvs/frames.csv"
  "controller_csv: controller.csv" "controller_csv: /var/lib/vvs/controller.csv"
  "  mode: auto                  # off | auto" "  mode: off                   # off | auto"
  "  path: overlay               #" "  # path: /var/lib/vvs/overlay #")
install(FILES ${gen}/vision-server.yaml DESTINATION /etc/vvs
        COMPONENT vision)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/hw/models/parts DESTINATION ${VVS_SHARE} COMPONENT vision
        FILES_MATCHING PATTERN "*.yaml" PATTERN "*.obj" PATTERN "*.mtl" PATTERN "*.png")
install(FILES ${PROJECT_SOURCE_DIR}/hw/models/cameras/paper-stereo.yaml
        DESTINATION ${VVS_SHARE}/cameras COMPONENT vision)
install(FILES ${PROJECT_SOURCE_DIR}/bringup/systemd/vision-server.service
        DESTINATION ${VVS_UNITS} COMPONENT vision)
install(FILES ${PROJECT_SOURCE_DIR}/docs/operator-guide.md ${PROJECT_SOURCE_DIR}/docs/calibration.md
        DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/vvs-vision COMPONENT vision)

# --- vvs-tools: the simulators and the paper's cell layout beside the data it
# names (../robots, ../cameras, ../parts as in hw/models/).
vvs_install_programs(tools fakecan-hub fakecan-fault sim-drives sim-modbus-drives cell-sim
                     vvs-shm-play)
install(FILES ${PROJECT_SOURCE_DIR}/hw/models/cells/paper-cell.yaml DESTINATION ${VVS_SHARE}/cells
        COMPONENT tools)
install(FILES ${PROJECT_SOURCE_DIR}/hw/models/robots/iiwa14.yaml DESTINATION ${VVS_SHARE}/robots
        COMPONENT tools)
endif()

# --- CPack
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME vvs)
set(CPACK_PACKAGE_VENDOR "VVS cell")
set(CPACK_PACKAGE_CONTACT "VVS cell team <vvs@localhost>")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_DEB_COMPONENT_INSTALL ON)
if(VVS_BUILD_HOST)
  set(CPACK_COMPONENTS_ALL controller vision tools)
else()
  set(CPACK_COMPONENTS_ALL controller)
endif()
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
# Dependencies from what the binaries link (dpkg-shlibdeps), per package.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_CONTROLLER_PACKAGE_NAME vvs-controller)
set(CPACK_DEBIAN_VISION_PACKAGE_NAME vvs-vision)
set(CPACK_DEBIAN_TOOLS_PACKAGE_NAME vvs-tools)
set(CPACK_COMPONENT_CONTROLLER_DESCRIPTION
    "Real-time servo controller of the VVS cell: servo-controller (CANopen CiA 402 or Modbus drives), its systemd unit, config and tools")
set(CPACK_COMPONENT_VISION_DESCRIPTION
    "Vision server of the VVS cell: stereo pose estimation on the GPU (EGL/OpenGL), PBVS, teaching and calibration")
set(CPACK_COMPONENT_TOOLS_DESCRIPTION
    "Hardware tools and simulators of the VVS cell: fakecan-hub, simulated drives, cell-sim")
# The unit's user, the link key; conffiles under /etc.
configure_file(${VVS_PACKAGING}/controller-postinst.in ${gen}/controller/postinst @ONLY)
configure_file(${VVS_PACKAGING}/vision-postinst.in ${gen}/vision/postinst @ONLY)
file(WRITE ${gen}/controller/conffiles
     "/etc/vvs/servo-controller.yaml\n/etc/vvs/robots/iiwa14.yaml\n")
file(WRITE ${gen}/vision/conffiles "/etc/vvs/vision-server.yaml\n")
file(CHMOD ${gen}/controller/postinst ${gen}/vision/postinst
     PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ
                 WORLD_EXECUTE)
set(CPACK_DEBIAN_CONTROLLER_PACKAGE_CONTROL_EXTRA ${gen}/controller/postinst
                                                  ${gen}/controller/conffiles)
set(CPACK_DEBIAN_VISION_PACKAGE_CONTROL_EXTRA ${gen}/vision/postinst ${gen}/vision/conffiles)
# vvs-can-setup and vvs-rt-check run ip (iproute2).
set(CPACK_DEBIAN_CONTROLLER_PACKAGE_DEPENDS "adduser, iproute2")
set(CPACK_DEBIAN_VISION_PACKAGE_DEPENDS "adduser")
# cell-sim renders the parts and the rig that vvs-vision installs.
set(CPACK_DEBIAN_TOOLS_PACKAGE_DEPENDS "vvs-vision (= ${PROJECT_VERSION})")
include(CPack)
