# Include direction between the library's layers (docs/architecture.md): every
# `#include "dcoupling/<folder>/..."` in include/dcoupling/<layer> and src/<layer> must name
# a folder the layer may depend on. Run: cmake -D ROOT=<source dir> -P check_layers.cmake
# (fails, listing each offending line). tests/layers/bad_tree is a tree that must fail.
cmake_minimum_required(VERSION 3.25)
if(NOT ROOT)
  message(FATAL_ERROR "check_layers: pass -D ROOT=<source dir>")
endif()

# Layer -> the folders it may include (itself included). Lower layers first.
set(allowed_core core)
set(allowed_geometry core geometry)
set(allowed_estimation core geometry estimation)
set(allowed_control core geometry estimation control)
set(allowed_analysis core geometry estimation control analysis)  # predictions: below sim
set(allowed_sim core geometry estimation control analysis sim)
set(allowed_studies core geometry estimation control analysis sim studies)  # runs simulations
set(allowed_localization core geometry estimation localization)
set(core_folders core geometry estimation control analysis sim studies localization)
set(allowed_io ${core_folders} io)
set(allowed_scenario ${core_folders} io scenario)  # yaml scenario files and their runs' records
set(allowed_codegen ${core_folders} io scenario codegen)  # the exported header (its kernels: below)
set(allowed_plot ${core_folders} io plot)
set(allowed_experiments ${core_folders} io scenario plot experiments)
set(allowed_runtime ${core_folders} io runtime)  # beside plot and experiments: the live loop
set(layers core geometry estimation control analysis sim studies localization io scenario codegen plot
           experiments runtime)

set(violations "")
# A new folder must take its place in the order above before anything checks it.
foreach(parent ${ROOT}/include/dcoupling ${ROOT}/src)
  file(GLOB children LIST_DIRECTORIES true ${parent}/*)
  foreach(child IN LISTS children)
    get_filename_component(name ${child} NAME)
    if(IS_DIRECTORY ${child} AND NOT name IN_LIST layers)
      string(APPEND violations "  ${child}: a folder with no place in the layer order\n")
    endif()
  endforeach()
endforeach()
# The kernels are copied into a self-contained header: they include nothing at all.
file(GLOB kernels ${ROOT}/src/codegen/*.h)
foreach(file IN LISTS kernels)
  file(STRINGS ${file} lines REGEX "^[ \t]*#[ \t]*include")
  foreach(line IN LISTS lines)
    file(RELATIVE_PATH rel ${ROOT} ${file})
    string(APPEND violations "  ${rel}: a kernel of the exported header includes nothing: ${line}\n")
  endforeach()
endforeach()
foreach(layer IN LISTS layers)
  file(GLOB_RECURSE files ${ROOT}/include/dcoupling/${layer}/*.hpp ${ROOT}/src/${layer}/*.hpp
                          ${ROOT}/src/${layer}/*.cpp)
  foreach(file IN LISTS files)
    file(STRINGS ${file} lines REGEX "^[ \t]*#[ \t]*include[ \t]*[\"<]dcoupling/[a-z_]+/")
    foreach(line IN LISTS lines)
      string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]*[\"<]dcoupling/([a-z_]+)/.*" "\\1" folder "${line}")
      if(NOT folder IN_LIST allowed_${layer})
        file(RELATIVE_PATH rel ${ROOT} ${file})
        string(APPEND violations "  ${rel}: ${layer}/ may not include ${folder}/: ${line}\n")
      endif()
    endforeach()
  endforeach()
endforeach()

# Installed headers (outside detail/ folders) never include a detail/ header: it is not installed.
file(GLOB_RECURSE installed ${ROOT}/include/dcoupling/*.hpp)
foreach(file IN LISTS installed)
  if(file MATCHES "/detail/")
    continue()
  endif()
  file(STRINGS ${file} lines REGEX "^[ \t]*#[ \t]*include[ \t]*[\"<]dcoupling/.*/detail/")
  foreach(line IN LISTS lines)
    file(RELATIVE_PATH rel ${ROOT} ${file})
    string(APPEND violations "  ${rel}: an installed header includes a detail/ header (not installed): ${line}\n")
  endforeach()
endforeach()

if(violations)
  message(FATAL_ERROR "check_layers: includes against the layer order (docs/architecture.md):\n${violations}")
endif()
message(STATUS "check_layers: every include points down the layers")
