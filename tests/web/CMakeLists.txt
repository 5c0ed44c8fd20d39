# The dashboard's tests (label web). test_web_units checks the pure helpers
# with node alone. test_web_dashboard drives Debian's chromium through
# playwright-core against the granaryd of this build; it fails with the reason
# when chromium or web/'s npm packages (npm ci) are missing, so a CI without
# them does not pass silently. Both are registered when node is found.
find_program(GRANARY_NODE node)
if(GRANARY_NODE)
  add_test(NAME test_web_units COMMAND ${GRANARY_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/units.test.mjs
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(test_web_units PROPERTIES LABELS "web" TIMEOUT 60)
endif()
if(GRANARY_NODE AND TARGET granaryd)
  add_test(NAME test_web_dashboard
           COMMAND ${GRANARY_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard.test.mjs
                   --granaryd $<TARGET_FILE:granaryd>
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(test_web_dashboard PROPERTIES LABELS "web" TIMEOUT 900)
else()
  message(STATUS "tests/web: node or granaryd missing, browser test not registered")
endif()
