# A project outside the dfq tree using the installed libdfq through find_package(dfq):
#   cmake -S examples/consumer -B build-consumer -DCMAKE_PREFIX_PATH=PREFIX && cmake --build build-consumer
# (the Makefile beside it builds the same program with pkg-config; docs/install.md).
cmake_minimum_required(VERSION 3.20)
project(dfq_consumer LANGUAGES C)
find_package(dfq 0.2 REQUIRED)
add_executable(dfq-consumer consumer.c)
set_target_properties(dfq-consumer PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON)
target_link_libraries(dfq-consumer PRIVATE dfq::dfq)
