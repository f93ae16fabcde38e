# The Python package `dcoupling` (pybind11 module `dcoupling._core` + pure-Python wrapper),
# laid out importable at <build>/python/dcoupling/. DCOUPLING_PYTHON: AUTO builds it when
# pybind11, the interpreter's headers and its numpy are found; ON requires them; OFF skips.
function(dcoupling_python_skip why)
  if(DCOUPLING_PYTHON STREQUAL "ON")
    message(FATAL_ERROR "DCOUPLING_PYTHON=ON: ${why}")
  endif()
  message(STATUS "dcoupling Python package: skipped (${why})")
endfunction()

# The bindings need the scenario layer (scenario files, summary.json) and io.
if(NOT TARGET dcoupling::scenario)
  dcoupling_python_skip("the scenario library is not built (DCOUPLING_BUILD_IO=OFF)")
  return()
endif()

# A sanitizer-built module would need its runtime preloaded into python.
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  dcoupling_python_skip("sanitizer build")
  return()
endif()

# The system interpreter (Debian's numpy), not the first python3 on PATH (pyenv shims).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Interpreter the Python package is built for")
endif()
find_package(Python3 3.8 COMPONENTS Interpreter Development.Module QUIET)
if(NOT Python3_FOUND)
  dcoupling_python_skip("no Python 3 interpreter with development headers")
  return()
endif()
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy" RESULT_VARIABLE numpy_missing
                OUTPUT_QUIET ERROR_QUIET)
if(numpy_missing)
  dcoupling_python_skip("${Python3_EXECUTABLE} has no numpy")
  return()
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT pybind11_FOUND)
  dcoupling_python_skip("pybind11 not found (Debian: pybind11-dev)")
  return()
endif()
message(STATUS "dcoupling Python package: for ${Python3_EXECUTABLE} (Python ${Python3_VERSION})")

set(DCOUPLING_PYTHON_PACKAGE_DIR ${PROJECT_BINARY_DIR}/python/dcoupling)
file(GLOB DCOUPLING_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pybind11_add_module(dcoupling_python MODULE ${DCOUPLING_PYTHON_SOURCES})
# pybind11 links with -flto, which makes GCC's lto-wrapper warn that it runs the LTRANS jobs one
# by one; -flto=auto lets it use the make jobserver or the cores, and says nothing.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_link_options(dcoupling_python PRIVATE -flto=auto)
endif()
target_link_libraries(dcoupling_python PRIVATE dcoupling::scenario dcoupling::survey dcoupling::runtime dcoupling_warnings)
# Unity batches (DCOUPLING_UNITY_BUILD): pybind11's headers parsed twice instead of once a file.
dcoupling_unity_batches(dcoupling_python)
set_target_properties(dcoupling_python PROPERTIES OUTPUT_NAME _core
                      LIBRARY_OUTPUT_DIRECTORY ${DCOUPLING_PYTHON_PACKAGE_DIR})

# The pure-Python files beside the module, copied on every build that changed them.
file(GLOB DCOUPLING_PYTHON_FILES LIST_DIRECTORIES false CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/dcoupling/*.py ${CMAKE_CURRENT_SOURCE_DIR}/dcoupling/*.pyi
     ${CMAKE_CURRENT_SOURCE_DIR}/dcoupling/py.typed)
set(copied)
foreach(source ${DCOUPLING_PYTHON_FILES})
  get_filename_component(name ${source} NAME)
  add_custom_command(OUTPUT ${DCOUPLING_PYTHON_PACKAGE_DIR}/${name}
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different ${source} ${DCOUPLING_PYTHON_PACKAGE_DIR}/${name}
                     DEPENDS ${source})
  list(APPEND copied ${DCOUPLING_PYTHON_PACKAGE_DIR}/${name})
endforeach()
add_custom_target(dcoupling_python_files ALL DEPENDS ${copied})
add_dependencies(dcoupling_python dcoupling_python_files)

# Installed into the interpreter's site directory under the install prefix
# (Debian: <prefix>/lib/python3.X/dist-packages, on sys.path for /usr/local and /usr).
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import site; print(any('dist-packages' in p for p in site.getsitepackages()))"
                OUTPUT_VARIABLE debian_layout OUTPUT_STRIP_TRAILING_WHITESPACE)
if(debian_layout STREQUAL "True")
  set(site_dir dist-packages)
else()
  set(site_dir site-packages)
endif()
set(DCOUPLING_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/${site_dir}"
    CACHE STRING "Where `cmake --install` puts the dcoupling package, relative to the prefix")
install(TARGETS dcoupling_python LIBRARY DESTINATION ${DCOUPLING_PYTHON_INSTALL_DIR}/dcoupling COMPONENT python)
install(FILES ${DCOUPLING_PYTHON_FILES} DESTINATION ${DCOUPLING_PYTHON_INSTALL_DIR}/dcoupling COMPONENT python)
set(DCOUPLING_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} PARENT_SCOPE)
