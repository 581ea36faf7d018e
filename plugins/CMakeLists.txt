# Distance backend plugins: one shared module each, loaded by name at run time.
function(craneguard_backend_plugin name)
  add_library(craneguard_backend_${name} MODULE ${ARGN})
  target_link_libraries(craneguard_backend_${name} PRIVATE craneguard)
  target_compile_options(craneguard_backend_${name} PRIVATE -Wall -Wextra)
  set_target_properties(craneguard_backend_${name} PROPERTIES
    LIBRARY_OUTPUT_DIRECTORY ${CRANEGUARD_PLUGIN_BUILD_DIR}
    INSTALL_RPATH "$ORIGIN/../..")
  install(TARGETS craneguard_backend_${name} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/craneguard/plugins)
endfunction()

add_subdirectory(brute)
add_subdirectory(eobb)
add_subdirectory(fcl)
add_subdirectory(dualtree)
add_subdirectory(nanoflann_exact)
