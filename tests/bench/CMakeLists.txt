# Benchmark programs that link the engine (built with everything, never run by
# the suite: tests/bench/run.sh runs them).
add_executable(probe_interleave probe_interleave.c)
target_link_libraries(probe_interleave PRIVATE granary_api)
