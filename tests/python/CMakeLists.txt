# The Python module's tests: pytest under /usr/bin/python3, one CTest test per file, against the
# built module (PYTHONPATH), the command (CRANEGUARD_CLI) and a small C++ reference program.
add_executable(python_reference reference.cc)
target_link_libraries(python_reference PRIVATE craneguard nlohmann_json::nlohmann_json)
add_dependencies(python_reference craneguard_python craneguard_cli craneguard_backend_eobb craneguard_backend_brute craneguard_backend_fcl)

set(python_test_env
  "PYTHONPATH=${CRANEGUARD_PYTHON_DIR}"
  "CRANEGUARD_CLI=$<TARGET_FILE:craneguard_cli>"
  "CRANEGUARD_REFERENCE=$<TARGET_FILE:python_reference>"
  "CRANEGUARD_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
  "MPLBACKEND=Agg"
  "PYTHONDONTWRITEBYTECODE=1")
if(CRANEGUARD_SANITIZE)
  # The interpreter is not instrumented: the ASan runtime must come first, and CPython's own
  # allocations at exit are not leaks of ours (the C++ tests check the library for leaks). The C++
  # runtime is preloaded with it: ASan looks up the __cxa_throw it intercepts when it starts, and
  # the interpreter, which does not link libstdc++, would leave it unresolved (the module's first
  # thrown exception then aborts in ASan's interceptor instead of reaching Python).
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so OUTPUT_VARIABLE asan_runtime OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so OUTPUT_VARIABLE cxx_runtime OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT IS_ABSOLUTE "${asan_runtime}" OR NOT EXISTS "${asan_runtime}" OR NOT IS_ABSOLUTE "${cxx_runtime}" OR NOT EXISTS "${cxx_runtime}")
    message(STATUS "craneguard: the compiler names no ASan or C++ runtime to preload; the Python tests are skipped in this build")
    return()
  endif()
  list(APPEND python_test_env "LD_PRELOAD=${asan_runtime}:${cxx_runtime}" "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")
endif()

foreach(name IN ITEMS clouds model distance world simulate errors outputs example cli_parity)
  add_test(NAME python.${name}
    COMMAND ${CRANEGUARD_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py)
  set_tests_properties(python.${name} PROPERTIES ENVIRONMENT "${python_test_env}" TIMEOUT 600)
endforeach()
