# station: the `station` executable (CLI) and, from the next issue on, its server library.
add_executable(station main.cc args.cc commands.cc bench.cc)
target_compile_options(station PRIVATE ${TRA_WARNINGS})
target_link_libraries(station PRIVATE tra_sim nlohmann_json::nlohmann_json)
