# Runs one file-reader fuzzer for SECONDS over CORPUS, first copying the seed files (SEEDS: files
# or folders, "|"-separated; missing ones are skipped, e.g. without the third-party test files) into it.
string(REPLACE "|" ";" seeds "${SEEDS}")
foreach(s IN LISTS seeds)
  if(IS_DIRECTORY "${s}")
    file(GLOB files "${s}/*.ply" "${s}/*.pcd" "${s}/*.urdf" "${s}/*.yaml" "${s}/*.bt" "${s}/*.ot")
  elseif(EXISTS "${s}")
    set(files "${s}")
  else()
    set(files "")
  endif()
  foreach(f IN LISTS files)
    get_filename_component(n "${f}" NAME)
    file(SIZE "${f}" bytes)
    if(bytes LESS 1048576)  # libFuzzer mutates small inputs; a 1 MB seed only slows it down
      file(COPY_FILE "${f}" "${CORPUS}/seed_${n}" ONLY_IF_DIFFERENT)
    endif()
  endforeach()
endforeach()
execute_process(COMMAND "${FUZZER}" -max_total_time=${SECONDS} -print_final_stats=1 -max_len=65536 -timeout=10
                        -rss_limit_mb=2048 -artifact_prefix=${ARTIFACTS} "${CORPUS}" RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${FUZZER} found a problem (exit ${rc}); the input is in ${ARTIFACTS}")
endif()
