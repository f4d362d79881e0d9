# Plugins built only for the tests: deliberately wrong ones for the loader's
# refusals and misbehaving ones for the host's isolation.
add_custom_target(handeye_test_plugins)

# handeye_abi_variant(<name> <definitions>...)
function(handeye_abi_variant name)
  handeye_add_plugin(${name} SOURCES abi_variant.cpp OUTPUT_DIRECTORY ${HANDEYE_TEST_PLUGIN_DIR} NO_INSTALL)
  target_compile_definitions(${name} PRIVATE HANDEYE_VARIANT_NAME="${name}" ${ARGN})
  add_dependencies(handeye_test_plugins ${name})
endfunction()

handeye_abi_variant(abi_good)
handeye_abi_variant(abi_learner VARIANT_KIND=3)
handeye_abi_variant(abi_bad_magic VARIANT_MAGIC=0xDEADBEEFu)
handeye_abi_variant(abi_major_mismatch VARIANT_ABI_MAJOR=99)
handeye_abi_variant(abi_minor_newer VARIANT_ABI_MINOR=99)
handeye_abi_variant(abi_short_struct VARIANT_STRUCT_SIZE=16)
handeye_abi_variant(abi_bad_kind VARIANT_KIND=42)
handeye_abi_variant(abi_bad_hash VARIANT_SDK_HASH="0000000000000000")
handeye_abi_variant(abi_bad_compiler VARIANT_COMPILER="clang 99")
handeye_abi_variant(abi_bad_stdlib VARIANT_STDLIB="libc++ abi=1")
handeye_abi_variant(abi_null_descriptor VARIANT_NULL_DESCRIPTOR)
handeye_abi_variant(abi_no_factory VARIANT_NO_FACTORY)
handeye_abi_variant(abi_throwing_factory VARIANT_THROWING_FACTORY)
handeye_abi_variant(abi_raw_throwing_factory VARIANT_RAW_THROWING_FACTORY)
handeye_abi_variant(abi_wrong_name VARIANT_DECLARED_NAME="someone_else")
# Two builds of one plugin, for reloading a changed file from disk.
handeye_abi_variant(abi_reload_v1 VARIANT_DECLARED_NAME="reload_probe" VARIANT_VERSION="1.0")
handeye_abi_variant(abi_reload_v2 VARIANT_DECLARED_NAME="reload_probe" VARIANT_VERSION="2.0")

# No entry symbol at all.
add_library(abi_no_entry MODULE no_entry.cpp)
set_target_properties(abi_no_entry PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY ${HANDEYE_TEST_PLUGIN_DIR})
add_dependencies(handeye_test_plugins abi_no_entry)
# An undefined symbol: dlopen(RTLD_NOW) must fail.
add_library(abi_undefined_symbol MODULE undefined_symbol.cpp)
target_link_libraries(abi_undefined_symbol PRIVATE handeye::sdk)
set_target_properties(abi_undefined_symbol PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY ${HANDEYE_TEST_PLUGIN_DIR})
add_dependencies(handeye_test_plugins abi_undefined_symbol)
# Not a shared object at all.
file(WRITE ${HANDEYE_TEST_PLUGIN_DIR}/abi_not_elf.so "this is not an ELF file\n")

# A behaviour whose misbehaviour is chosen by its parameters.
handeye_add_plugin(test_behaviour SOURCES test_behaviour.cpp OUTPUT_DIRECTORY ${HANDEYE_TEST_PLUGIN_DIR} NO_INSTALL)
target_compile_options(test_behaviour PRIVATE ${HANDEYE_WARNINGS})
add_dependencies(handeye_test_plugins test_behaviour)
