# cmake --install: the CLI, the library behind include/casg/casg.h (casg::casg), its CMake package
# (find_package(casg 0.2)), a pkg-config file, the bundled CLIP vocabulary and the licences.
# The C API is the installed surface: the internal C++ headers (core/, io/, model/ ...) stay in
# the source tree, so an install claims no generic include names.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# The casg_* libraries a target links, dependents before their dependencies (the order a static
# link line needs).
function(casg_internal_libraries target out)
  set(order "")
  function(casg_visit t)
    get_property(seen GLOBAL PROPERTY casg_visited_${t})
    if(seen)
      return()
    endif()
    set_property(GLOBAL PROPERTY casg_visited_${t} TRUE)
    get_target_property(deps ${t} LINK_LIBRARIES)
    get_target_property(interface_deps ${t} INTERFACE_LINK_LIBRARIES)
    foreach(d IN LISTS deps interface_deps)
      if(d MATCHES "^casg_" AND TARGET ${d})
        casg_visit(${d})
      endif()
    endforeach()
    get_property(order GLOBAL PROPERTY casg_link_order)
    set_property(GLOBAL PROPERTY casg_link_order ${t} ${order})
  endfunction()
  set_property(GLOBAL PROPERTY casg_link_order "")
  casg_visit(${target})
  get_property(order GLOBAL PROPERTY casg_link_order)
  list(REMOVE_ITEM order ${target})
  set(${out} ${order} PARENT_SCOPE)
endfunction()

# Two components: `cli` (the casg binary and the data it reads) and `library` (what a program
# that links casg needs); `cmake --install` without --component installs both.
install(TARGETS casg RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT cli)
install(FILES data/clip/bpe_simple_vocab_16e6.txt.gz data/clip/LICENSE
        DESTINATION ${CMAKE_INSTALL_DATADIR}/casg/clip COMPONENT cli)
install(FILES include/casg/casg.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/casg COMPONENT library)

# A static libcasg.a needs the internal archives at link time: they go to lib/casg/ with their
# dependencies named in the package. A shared libcasg.so has them inside it.
get_target_property(casg_library_type casg_capi TYPE)
set(CASG_STATIC_PACKAGE OFF)
set(casg_private_libs "")
if(casg_library_type STREQUAL "STATIC_LIBRARY")
  set(CASG_STATIC_PACKAGE ON)
  casg_internal_libraries(casg_capi casg_internals)
  install(TARGETS ${casg_internals} EXPORT casgTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}/casg COMPONENT library)
  set(casg_private_libs "-L\${libdir}/casg")
  foreach(lib IN LISTS casg_internals)
    string(APPEND casg_private_libs " -l${lib}")
  endforeach()
  # The shared system libraries, named here rather than as Requires.private: `pkg-config
  # --static` would otherwise ask for their own static dependencies (libsndfile's codecs).
  string(APPEND casg_private_libs " -lvulkan -lsndfile -lsoxr -lebur128 -lassimp -lz -lstdc++ -lm -pthread")
endif()
install(TARGETS casg_capi EXPORT casgTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT library
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT library
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set_target_properties(casg_capi PROPERTIES EXPORT_NAME casg)

set(casg_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/casg)
install(EXPORT casgTargets NAMESPACE casg:: DESTINATION ${casg_cmake_dir} COMPONENT library)
configure_package_config_file(cmake/casgConfig.cmake.in ${PROJECT_BINARY_DIR}/casgConfig.cmake
                              INSTALL_DESTINATION ${casg_cmake_dir})
# 0.x: a minor release may change the API, so find_package(casg 0.2) accepts 0.2.* only.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/casgConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/casgConfig.cmake ${PROJECT_BINARY_DIR}/casgConfigVersion.cmake
        DESTINATION ${casg_cmake_dir} COMPONENT library)

# pkg-config, relocatable: the prefix is found from the .pc file's own place.
set(casg_pc_dir ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
file(RELATIVE_PATH casg_pc_to_prefix /${casg_pc_dir} /)
string(REGEX REPLACE "/$" "" casg_pc_to_prefix "${casg_pc_to_prefix}")
configure_file(cmake/casg.pc.in ${PROJECT_BINARY_DIR}/casg.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/casg.pc DESTINATION ${casg_pc_dir} COMPONENT library)
install(FILES LICENSE README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT library)
