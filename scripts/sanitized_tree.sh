# Sourced by scripts/sanitize and scripts/fuzz: the one clang tree both use, so that CI compiles the
# sources once under the sanitizers. Sets build_dir (build-sanitize/, or $CARAVAN_SANITIZE_BUILD_DIR)
# and configures it when it has no CMakeCache.txt: clang, -O1 with line tables (stack traces with
# file:line), AddressSanitizer and UndefinedBehaviorSanitizer that stop at the first report, libFuzzer's
# coverage instrumentation in every object (the fuzzer needs it in the loader chain; elsewhere the
# sanitizer runtime's empty hooks answer it), the tests and the fuzz target on, no benchmarks.
build_dir=${CARAVAN_SANITIZE_BUILD_DIR:-build-sanitize}
sanitizers="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
if [ ! -f "$build_dir/CMakeCache.txt" ]; then
  generator=()
  command -v ninja >/dev/null && generator=(-G Ninja)
  CC=clang CXX=clang++ cmake -S . -B "$build_dir" "${generator[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" \
    -DCMAKE_CXX_FLAGS="$sanitizers -fsanitize=fuzzer-no-link" \
    -DCMAKE_EXE_LINKER_FLAGS="$sanitizers" \
    -DCARAVAN_FUZZ=ON -DCARAVAN_NATIVE=OFF -DCARAVAN_BUILD_TESTS=ON -DCARAVAN_BUILD_BENCH=OFF \
    -DCARAVAN_VIEWER=OFF -DCARAVAN_PYTHON=OFF -DCARAVAN_WERROR="${CARAVAN_WERROR:-OFF}"
else
  # Trees configured before the viewer became a bundle that scripts/setup makes (issue 13).
  cmake -S . -B "$build_dir" -DCARAVAN_VIEWER=OFF -DCARAVAN_PYTHON=OFF >/dev/null
fi
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
