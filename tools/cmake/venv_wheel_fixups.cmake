# Included by tools/build_interfaces.sh through CMAKE_PROJECT_INCLUDE: adapts the CMake exports
# of the pip-installed ROS 2 wheels to this venv. Not used by colcon on a real ROS install.
#
# The wheels were built in a manylinux container and their exported
# <pkg>__rosidl_generator_py targets name that container's Python and NumPy include
# directories (/opt/python/cp312-cp312/...) in INTERFACE_INCLUDE_DIRECTORIES. CMake refuses to
# generate a build that links a target with a missing include directory, so at the end of the
# top-level directory (after every find_package) each missing Python or NumPy include directory
# of an imported target is replaced by this interpreter's own.

function(_venv_wheel_fix_include_directories)
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
  get_directory_property(_targets DIRECTORY "${CMAKE_SOURCE_DIR}" IMPORTED_TARGETS)
  set(_fixed 0)
  foreach(_target IN LISTS _targets)
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _dirs)
      continue()
    endif()
    set(_new "")
    set(_changed FALSE)
    foreach(_dir IN LISTS _dirs)
      if(_dir MATCHES "^\\$<" OR EXISTS "${_dir}")
        list(APPEND _new "${_dir}")
      elseif(_dir MATCHES "numpy/_?core/include$")
        list(APPEND _new ${Python3_NumPy_INCLUDE_DIRS})
        set(_changed TRUE)
      elseif(_dir MATCHES "/include/python3\\.[0-9]+$")
        list(APPEND _new ${Python3_INCLUDE_DIRS})
        set(_changed TRUE)
      else()
        message(WARNING "${_target}: dropping missing include directory ${_dir}")
        set(_changed TRUE)
      endif()
    endforeach()
    if(_changed)
      list(REMOVE_DUPLICATES _new)
      set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_new}")
      math(EXPR _fixed "${_fixed} + 1")
    endif()
  endforeach()
  message(STATUS "venv wheel fix-ups: include directories of ${_fixed} imported targets "
    "pointed at the wheels' build container; now ${Python3_INCLUDE_DIRS} and "
    "${Python3_NumPy_INCLUDE_DIRS}")
endfunction()

if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _venv_wheel_fix_include_directories)
endif()
