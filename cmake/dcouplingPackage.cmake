# Packaging helpers: every installed library goes through dcoupling_package_library().
#
#   dcoupling_package_library(<target> COMPONENT <component> [EXPORT_NAME <name>])
#
# puts <target> into the export set of <component> (installed as
# lib/cmake/dcoupling/dcoupling-<component>-targets.cmake, imported as dcoupling::<name>),
# gives it VERSION/SOVERSION, position-independent code, hidden inline symbols and, in a
# shared build, the export list of cmake/dcoupling.map. A new component also needs its
# lines in cmake/dcouplingConfig.cmake.in (which components it needs, which packages).
include(GNUInstallDirs)

function(dcoupling_package_library target)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "COMPONENT;EXPORT_NAME" "")
  if(NOT arg_COMPONENT)
    message(FATAL_ERROR "dcoupling_package_library(${target}): COMPONENT is required")
  endif()
  if(arg_EXPORT_NAME)
    set_target_properties(${target} PROPERTIES EXPORT_NAME ${arg_EXPORT_NAME})
  endif()
  # 0.x: a minor release may break the ABI, so the soname carries major.minor.
  set_target_properties(${target} PROPERTIES
    VERSION ${PROJECT_VERSION}
    SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
    POSITION_INDEPENDENT_CODE ON
    VISIBILITY_INLINES_HIDDEN ON
    # No <target>_EXPORTS define in a shared build (the export list is the map's): the objects
    # are compiled as in a static build, so one compile cache serves both.
    DEFINE_SYMBOL "")
  if(BUILD_SHARED_LIBS AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang" AND NOT APPLE)
    target_link_options(${target} PRIVATE "LINKER:--version-script=${PROJECT_SOURCE_DIR}/cmake/dcoupling.map")
    set_property(TARGET ${target} APPEND PROPERTY LINK_DEPENDS ${PROJECT_SOURCE_DIR}/cmake/dcoupling.map)
  endif()
  install(TARGETS ${target} EXPORT dcoupling-${arg_COMPONENT}-targets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  # One install(EXPORT) per component, however many targets it holds.
  get_property(exported GLOBAL PROPERTY DCOUPLING_EXPORTED_COMPONENTS)
  if(NOT arg_COMPONENT IN_LIST exported)
    set_property(GLOBAL APPEND PROPERTY DCOUPLING_EXPORTED_COMPONENTS ${arg_COMPONENT})
    install(EXPORT dcoupling-${arg_COMPONENT}-targets NAMESPACE dcoupling::
            DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dcoupling)
  endif()
endfunction()
