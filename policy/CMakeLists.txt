# policy: datasets, encoders, TRA and its baselines, trainer, inference. The only folder that
# includes torch; its public headers (include/policy) do not, so nothing else pays for it.
find_package(Torch REQUIRED)
# WordNet (wordnet-dev): the instruction encoder's lexical prior for words it never trained on
find_library(WORDNET_LIBRARY NAMES wordnet REQUIRED)
find_path(WORDNET_INCLUDE_DIR NAMES wn.h REQUIRED)
file(GLOB_RECURSE TRA_POLICY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(tra_policy STATIC ${TRA_POLICY_SOURCES})
target_include_directories(tra_policy PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                      PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# torch's headers warn under -Wshadow and -Wpedantic; ours stay strict
target_compile_options(tra_policy PRIVATE ${TRA_WARNINGS})
target_link_libraries(tra_policy PUBLIC tra_sim nlohmann_json::nlohmann_json
                                 PRIVATE ${TORCH_LIBRARIES} ${WORDNET_LIBRARY})
target_include_directories(tra_policy SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS} ${WORDNET_INCLUDE_DIR})

file(GLOB TRA_POLICY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test/*_test.cc)
tra_gtests(SOURCES ${TRA_POLICY_TESTS} LABEL policy LIBRARIES tra_policy ${TORCH_LIBRARIES}
           INCLUDES ${CMAKE_CURRENT_SOURCE_DIR}/src SYSTEM_INCLUDES ${TORCH_INCLUDE_DIRS})
