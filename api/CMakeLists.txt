# Scene and result formats (JSON with jansson, HDF5), and the `granary` CLI.
file(GLOB API_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.c)
add_library(granary_api STATIC ${API_SOURCES})
target_include_directories(granary_api PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                       PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${HDF5_INCLUDE_DIRS})
target_compile_definitions(granary_api PRIVATE H5_USE_110_API_DEFAULT=0 ${HDF5_DEFINITIONS})
target_link_libraries(granary_api PUBLIC granary_core PkgConfig::JANSSON ${HDF5_C_LIBRARIES})

file(GLOB CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.c)
if(CLI_SOURCES)
  add_executable(granary ${CLI_SOURCES})
  target_include_directories(granary PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cli)
  # the daemon client commands (cli/client_*.c) speak HTTP through libcurl
  find_package(CURL REQUIRED)
  target_link_libraries(granary PRIVATE granary_api CURL::libcurl)
endif()
