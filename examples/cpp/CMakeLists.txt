# A project of your own on the installed Caravan package (issue 13, item 2):
#   cmake -S examples/cpp -B build-example -DCMAKE_PREFIX_PATH=/where/caravan/is/installed
#   cmake --build build-example && build-example/step_push && build-example/quickstart
cmake_minimum_required(VERSION 3.25)
project(caravan_example LANGUAGES CXX)

find_package(caravan 0.1 REQUIRED)

add_executable(step_push step_push.cpp)
target_compile_features(step_push PRIVATE cxx_std_20)
target_link_libraries(step_push PRIVATE caravan::caravan)
# The C++ quick start of docs/api.md: a team in code, the controller on the single-rigid-body plant.
add_executable(quickstart quickstart.cpp)
target_compile_features(quickstart PRIVATE cxx_std_20)
target_link_libraries(quickstart PRIVATE caravan::caravan)
install(TARGETS step_push quickstart RUNTIME DESTINATION bin)
