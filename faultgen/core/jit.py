"""The compile options of every faultgen kernel, defined once.

``error_model="numpy"``: a float division by zero gives inf or nan as IEEE 754 says (the step
loop's finiteness checks then report it), instead of numba's default Python model, which tests
every divisor and raises ``ZeroDivisionError``.  The arithmetic is the same, so are the results
(``benchmarks/output_change.py``: byte-identical shards); the loops lose a branch per division
(≈ 3 % of a generate, decision 0059).
"""
#: Options of every kernel: cached on disk, numpy's error model.
KERNEL = dict(cache=True, error_model="numpy")
#: Options of the kernels only other kernels call: also without the CPython and C-function wrappers
#: numba otherwise builds for every dispatcher (compile time, issue 32).  Such a kernel cannot be
#: called from Python (the tests call the others, e.g. the defect helpers).
INTERNAL = dict(KERNEL, no_cpython_wrapper=True, no_cfunc_wrapper=True)
