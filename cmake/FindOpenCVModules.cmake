# Finds individual OpenCV 4 modules from Debian's per-module -dev packages.
# Debian ships OpenCVConfig.cmake only in the libopencv-dev meta-package, which
# pulls in every module (dnn, viz, contrib...); we want just the few we use.
#   find_package(OpenCVModules 4.6 REQUIRED COMPONENTS core imgproc ...)
# defines OpenCV::<module> imported targets.
find_path(OpenCVModules_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4)
find_path(OpenCVModules_CONFIG_INCLUDE_DIR opencv2/cvconfig.h
          PATHS /usr/include/${CMAKE_LIBRARY_ARCHITECTURE} PATH_SUFFIXES opencv4)
if(OpenCVModules_INCLUDE_DIR AND EXISTS ${OpenCVModules_INCLUDE_DIR}/opencv2/core/version.hpp)
  file(STRINGS ${OpenCVModules_INCLUDE_DIR}/opencv2/core/version.hpp _cv_ver
       REGEX "#define CV_VERSION_(MAJOR|MINOR|REVISION) ")
  string(REGEX REPLACE ".*MAJOR +([0-9]+).*" "\\1" _maj "${_cv_ver}")
  string(REGEX REPLACE ".*MINOR +([0-9]+).*" "\\1" _min "${_cv_ver}")
  string(REGEX REPLACE ".*REVISION +([0-9]+).*" "\\1" _rev "${_cv_ver}")
  set(OpenCVModules_VERSION "${_maj}.${_min}.${_rev}")
endif()

set(_cv_libs)
foreach(module IN LISTS OpenCVModules_FIND_COMPONENTS)
  find_library(OpenCVModules_${module}_LIBRARY opencv_${module})
  if(OpenCVModules_${module}_LIBRARY)
    set(OpenCVModules_${module}_FOUND TRUE)
    list(APPEND _cv_libs OpenCVModules_${module}_LIBRARY)
  endif()
endforeach()

include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(OpenCVModules
  REQUIRED_VARS OpenCVModules_INCLUDE_DIR OpenCVModules_CONFIG_INCLUDE_DIR
  VERSION_VAR OpenCVModules_VERSION
  HANDLE_COMPONENTS)

if(OpenCVModules_FOUND)
  foreach(module IN LISTS OpenCVModules_FIND_COMPONENTS)
    if(NOT TARGET OpenCV::${module})
      add_library(OpenCV::${module} UNKNOWN IMPORTED GLOBAL)
      set_target_properties(OpenCV::${module} PROPERTIES
        IMPORTED_LOCATION "${OpenCVModules_${module}_LIBRARY}"
        INTERFACE_INCLUDE_DIRECTORIES
          "${OpenCVModules_INCLUDE_DIR};${OpenCVModules_CONFIG_INCLUDE_DIR}")
    endif()
  endforeach()
endif()
