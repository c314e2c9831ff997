# FindMuJoCo: Debian's libmujoco-dev (2.2.2) headers and shared library.
#
# Debian also ships mujocoConfig.cmake, but its imported target lists /usr/include/libqhull_r/ as
# an interface include directory, so CMake refuses to generate unless libqhull-dev is installed
# (shared/reference/mujoco-notes.md section 1). libmujoco itself needs no qhull headers, so this
# module finds the header and the library directly.
#
# Result: MuJoCo_FOUND, MuJoCo_VERSION (from mjVERSION_HEADER, e.g. 222 -> 2.2.2) and the
# imported target MuJoCo::MuJoCo.
find_path(MuJoCo_INCLUDE_DIR NAMES mujoco/mujoco.h)
find_library(MuJoCo_LIBRARY NAMES mujoco)

if(MuJoCo_INCLUDE_DIR AND EXISTS "${MuJoCo_INCLUDE_DIR}/mujoco/mujoco.h")
  file(STRINGS "${MuJoCo_INCLUDE_DIR}/mujoco/mujoco.h" _mujoco_version_line
    REGEX "^#define mjVERSION_HEADER [0-9]+")
  string(REGEX REPLACE "^#define mjVERSION_HEADER ([0-9]+).*" "\\1" _mujoco_version_number
    "${_mujoco_version_line}")
  if(_mujoco_version_number MATCHES "^[0-9][0-9][0-9]$")
    string(SUBSTRING "${_mujoco_version_number}" 0 1 _mujoco_major)
    string(SUBSTRING "${_mujoco_version_number}" 1 1 _mujoco_minor)
    string(SUBSTRING "${_mujoco_version_number}" 2 1 _mujoco_patch)
    set(MuJoCo_VERSION "${_mujoco_major}.${_mujoco_minor}.${_mujoco_patch}")
  endif()
endif()

include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(MuJoCo
  REQUIRED_VARS MuJoCo_LIBRARY MuJoCo_INCLUDE_DIR
  VERSION_VAR MuJoCo_VERSION)

if(MuJoCo_FOUND AND NOT TARGET MuJoCo::MuJoCo)
  add_library(MuJoCo::MuJoCo SHARED IMPORTED)
  set_target_properties(MuJoCo::MuJoCo PROPERTIES
    IMPORTED_LOCATION "${MuJoCo_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${MuJoCo_INCLUDE_DIR}")
endif()
mark_as_advanced(MuJoCo_INCLUDE_DIR MuJoCo_LIBRARY)
