// A shared object without the handeye entry symbol.
extern "C" int some_other_library_function(void) { return 42; }
