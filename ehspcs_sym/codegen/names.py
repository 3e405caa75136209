"""Names in generated C: the reserved-name policy.

Generated C is compiled next to the headers it includes (``<math.h>``,
``<stddef.h>``, ``<float.h>``, ``<string.h>``, the FMI 2.0 headers) and,
in GNU mode, gcc's predefined macros.  The policy:

1. Every file-scope identifier the generator writes is ``<prefix>_<name>``
   with ``<name>`` fixed by the generator (``rhs``, ``params``, ``NX``, ...),
   ``<prefix>_rt_*`` (the runtime) or ``<prefix>_casadi_*`` (CasADi's C).
   Model names never become file-scope identifiers: states and inputs are
   vector entries, names are string literals.  After rendering, every
   ``<prefix>_...`` token is checked against the reserved names below, so
   even a prefix such as ``M`` or ``FP`` cannot produce ``M_PI``.
2. Parameters are struct fields (``p->R_w``), which a macro of the same
   name would replace, so a parameter name is refused when it begins with
   an underscore (reserved to the implementation), is in
   :data:`RESERVED_MACROS` (every macro of the included C99/POSIX/GNU
   headers, the errno names, gcc's predefined ``unix``/``linux``/...), or
   begins with ``fmi2``/``fmi3``/``FMI2``/``FMI3`` (the FMI namespace), or
   is one of :data:`CASADI_MACROS`, the macros of the generated
   ``<prefix>_casadi.h`` (``casadi_real``, ``casadi_int``), which a program
   including that header before ``<prefix>.h`` would substitute.
3. A prefix is refused when it begins with an underscore, when it is not
   the start of a CasADi function name (``<prefix>_casadi_rhs``, ...:
   CasADi's rule, a letter, then letters, digits and single underscores,
   so no ``__`` and no trailing ``_``), when one of its
   components after the first is ``rt`` or ``casadi`` (``P_rt`` and
   ``P_casadi`` would take the runtime and CasADi names of ``P``), when its
   last component after the first is ``closed`` (``P_closed_loop`` is the
   closed-loop function in ``P_loop.h`` and the loop type in
   ``P_closed_loop.h``, so the headers of ``P`` and ``P_closed`` could not
   be included together), or when a generated header would shadow a system
   or FMI header (``math``, ``stddef``, ``fmi2Functions``, ..., compared
   case-insensitively).  Every other pair of accepted prefixes shares no
   identifier of a generated header (``tests/test_names.py`` checks every
   split of every header identifier) except ``P`` and ``P_loop``:
   ``P_loop.h``/``.c`` would be both the library of one and the loop of the
   other (with the header guard ``P_loop_h_``).  Model names such as
   ``rc_loop`` stay allowed, so such a pair is documented, not refused.

:data:`RESERVED_MACROS` was read from ``gcc -std=gnu99 -D_GNU_SOURCE -dM -E``
over the included headers plus ``<stdio.h>``, ``<stdlib.h>``,
``<errno.h>``, ``<limits.h>`` and ``<stdint.h>`` (glibc, gcc 12);
``tests/test_names.py`` re-reads the compiler of the machine it runs on and
fails if a macro is missing.
"""

from __future__ import annotations

import re

RESERVED_MACROS = frozenset(
    """
    AIO_PRIO_DELTA_MAX BC_BASE_MAX BC_DIM_MAX BC_SCALE_MAX BC_STRING_MAX BIG_ENDIAN BOOL_MAX BOOL_WIDTH
    BUFSIZ BYTE_ORDER CHARCLASS_NAME_MAX CHAR_BIT CHAR_MAX CHAR_MIN CHAR_WIDTH COLL_WEIGHTS_MAX DBL_DIG
    DBL_EPSILON DBL_MANT_DIG DBL_MAX DBL_MAX_10_EXP DBL_MAX_EXP DBL_MIN DBL_MIN_10_EXP DBL_MIN_EXP
    DECIMAL_DIG DELAYTIMER_MAX E2BIG EACCES EADDRINUSE EADDRNOTAVAIL EADV EAFNOSUPPORT EAGAIN EALREADY
    EBADE EBADF EBADFD EBADMSG EBADR EBADRQC EBADSLT EBFONT EBUSY ECANCELED ECHILD ECHRNG ECOMM
    ECONNABORTED ECONNREFUSED ECONNRESET EDEADLK EDEADLOCK EDESTADDRREQ EDOM EDOTDOT EDQUOT EEXIST
    EFAULT EFBIG EHOSTDOWN EHOSTUNREACH EHWPOISON EIDRM EILSEQ EINPROGRESS EINTR EINVAL EIO EISCONN
    EISDIR EISNAM EKEYEXPIRED EKEYREJECTED EKEYREVOKED EL2HLT EL2NSYNC EL3HLT EL3RST ELIBACC ELIBBAD
    ELIBEXEC ELIBMAX ELIBSCN ELNRNG ELOOP EMEDIUMTYPE EMFILE EMLINK EMSGSIZE EMULTIHOP ENAMETOOLONG
    ENAVAIL ENETDOWN ENETRESET ENETUNREACH ENFILE ENOANO ENOBUFS ENOCSI ENODATA ENODEV ENOENT ENOEXEC
    ENOKEY ENOLCK ENOLINK ENOMEDIUM ENOMEM ENOMSG ENONET ENOPKG ENOPROTOOPT ENOSPC ENOSR ENOSTR ENOSYS
    ENOTBLK ENOTCONN ENOTDIR ENOTEMPTY ENOTNAM ENOTRECOVERABLE ENOTSOCK ENOTSUP ENOTTY ENOTUNIQ ENXIO
    EOF EOPNOTSUPP EOVERFLOW EOWNERDEAD EPERM EPFNOSUPPORT EPIPE EPROTO EPROTONOSUPPORT EPROTOTYPE
    ERANGE EREMCHG EREMOTE EREMOTEIO ERESTART ERFKILL EROFS ESHUTDOWN ESOCKTNOSUPPORT ESPIPE ESRCH
    ESRMNT ESTALE ESTRPIPE ETIME ETIMEDOUT ETOOMANYREFS ETXTBSY EUCLEAN EUNATCH EUSERS EWOULDBLOCK
    EXDEV EXFULL EXIT_FAILURE EXIT_SUCCESS EXPR_NEST_MAX FD_CLR FD_ISSET FD_SET FD_SETSIZE FD_ZERO
    FILENAME_MAX FLT_DIG FLT_EPSILON FLT_EVAL_METHOD FLT_MANT_DIG FLT_MAX FLT_MAX_10_EXP FLT_MAX_EXP
    FLT_MIN FLT_MIN_10_EXP FLT_MIN_EXP FLT_RADIX FLT_ROUNDS FOPEN_MAX FP_ILOGB0 FP_ILOGBNAN FP_INFINITE
    FP_INT_DOWNWARD FP_INT_TONEAREST FP_INT_TONEARESTFROMZERO FP_INT_TOWARDZERO FP_INT_UPWARD FP_LLOGB0
    FP_LLOGBNAN FP_NAN FP_NORMAL FP_SUBNORMAL FP_ZERO HOST_NAME_MAX HUGE_VAL HUGE_VALF HUGE_VALL
    HUGE_VAL_F128 HUGE_VAL_F32 HUGE_VAL_F32X HUGE_VAL_F64 HUGE_VAL_F64X INFINITY INT16_C INT16_MAX
    INT16_MIN INT16_WIDTH INT32_C INT32_MAX INT32_MIN INT32_WIDTH INT64_C INT64_MAX INT64_MIN
    INT64_WIDTH INT8_C INT8_MAX INT8_MIN INT8_WIDTH INTMAX_C INTMAX_MAX INTMAX_MIN INTMAX_WIDTH
    INTPTR_MAX INTPTR_MIN INTPTR_WIDTH INT_FAST16_MAX INT_FAST16_MIN INT_FAST16_WIDTH INT_FAST32_MAX
    INT_FAST32_MIN INT_FAST32_WIDTH INT_FAST64_MAX INT_FAST64_MIN INT_FAST64_WIDTH INT_FAST8_MAX
    INT_FAST8_MIN INT_FAST8_WIDTH INT_LEAST16_MAX INT_LEAST16_MIN INT_LEAST16_WIDTH INT_LEAST32_MAX
    INT_LEAST32_MIN INT_LEAST32_WIDTH INT_LEAST64_MAX INT_LEAST64_MIN INT_LEAST64_WIDTH INT_LEAST8_MAX
    INT_LEAST8_MIN INT_LEAST8_WIDTH INT_MAX INT_MIN INT_WIDTH IOV_MAX LDBL_DIG LDBL_EPSILON
    LDBL_MANT_DIG LDBL_MAX LDBL_MAX_10_EXP LDBL_MAX_EXP LDBL_MIN LDBL_MIN_10_EXP LDBL_MIN_EXP LINE_MAX
    LITTLE_ENDIAN LLONG_MAX LLONG_MIN LLONG_WIDTH LOGIN_NAME_MAX LONG_BIT LONG_LONG_MAX LONG_LONG_MIN
    LONG_MAX LONG_MIN LONG_WIDTH L_ctermid L_cuserid L_tmpnam MATH_ERREXCEPT MATH_ERRNO MAXFLOAT
    MAX_CANON MAX_INPUT MB_CUR_MAX MB_LEN_MAX MQ_PRIO_MAX M_1_PI M_1_PIf M_1_PIf128 M_1_PIf32
    M_1_PIf32x M_1_PIf64 M_1_PIf64x M_1_PIl M_2_PI M_2_PIf M_2_PIf128 M_2_PIf32 M_2_PIf32x M_2_PIf64
    M_2_PIf64x M_2_PIl M_2_SQRTPI M_2_SQRTPIf M_2_SQRTPIf128 M_2_SQRTPIf32 M_2_SQRTPIf32x M_2_SQRTPIf64
    M_2_SQRTPIf64x M_2_SQRTPIl M_E M_Ef M_Ef128 M_Ef32 M_Ef32x M_Ef64 M_Ef64x M_El M_LN10 M_LN10f
    M_LN10f128 M_LN10f32 M_LN10f32x M_LN10f64 M_LN10f64x M_LN10l M_LN2 M_LN2f M_LN2f128 M_LN2f32
    M_LN2f32x M_LN2f64 M_LN2f64x M_LN2l M_LOG10E M_LOG10Ef M_LOG10Ef128 M_LOG10Ef32 M_LOG10Ef32x
    M_LOG10Ef64 M_LOG10Ef64x M_LOG10El M_LOG2E M_LOG2Ef M_LOG2Ef128 M_LOG2Ef32 M_LOG2Ef32x M_LOG2Ef64
    M_LOG2Ef64x M_LOG2El M_PI M_PI_2 M_PI_2f M_PI_2f128 M_PI_2f32 M_PI_2f32x M_PI_2f64 M_PI_2f64x
    M_PI_2l M_PI_4 M_PI_4f M_PI_4f128 M_PI_4f32 M_PI_4f32x M_PI_4f64 M_PI_4f64x M_PI_4l M_PIf M_PIf128
    M_PIf32 M_PIf32x M_PIf64 M_PIf64x M_PIl M_SQRT1_2 M_SQRT1_2f M_SQRT1_2f128 M_SQRT1_2f32
    M_SQRT1_2f32x M_SQRT1_2f64 M_SQRT1_2f64x M_SQRT1_2l M_SQRT2 M_SQRT2f M_SQRT2f128 M_SQRT2f32
    M_SQRT2f32x M_SQRT2f64 M_SQRT2f64x M_SQRT2l NAME_MAX NAN NFDBITS NGROUPS_MAX NL_ARGMAX NL_LANGMAX
    NL_MSGMAX NL_NMAX NL_SETMAX NL_TEXTMAX NULL NZERO PATH_MAX PDP_ENDIAN PIPE_BUF
    PTHREAD_DESTRUCTOR_ITERATIONS PTHREAD_KEYS_MAX PTHREAD_STACK_MIN PTRDIFF_MAX PTRDIFF_MIN
    PTRDIFF_WIDTH P_tmpdir RAND_MAX RENAME_EXCHANGE RENAME_NOREPLACE RENAME_WHITEOUT RE_DUP_MAX
    RTSIG_MAX SCHAR_MAX SCHAR_MIN SCHAR_WIDTH SEEK_CUR SEEK_DATA SEEK_END SEEK_HOLE SEEK_SET
    SEM_VALUE_MAX SHRT_MAX SHRT_MIN SHRT_WIDTH SIG_ATOMIC_MAX SIG_ATOMIC_MIN SIG_ATOMIC_WIDTH SIZE_MAX
    SIZE_WIDTH SNAN SNANF SNANF128 SNANF32 SNANF32X SNANF64 SNANF64X SNANL SSIZE_MAX TMP_MAX
    TTY_NAME_MAX UCHAR_MAX UCHAR_WIDTH UINT16_C UINT16_MAX UINT16_WIDTH UINT32_C UINT32_MAX
    UINT32_WIDTH UINT64_C UINT64_MAX UINT64_WIDTH UINT8_C UINT8_MAX UINT8_WIDTH UINTMAX_C UINTMAX_MAX
    UINTMAX_WIDTH UINTPTR_MAX UINTPTR_WIDTH UINT_FAST16_MAX UINT_FAST16_WIDTH UINT_FAST32_MAX
    UINT_FAST32_WIDTH UINT_FAST64_MAX UINT_FAST64_WIDTH UINT_FAST8_MAX UINT_FAST8_WIDTH
    UINT_LEAST16_MAX UINT_LEAST16_WIDTH UINT_LEAST32_MAX UINT_LEAST32_WIDTH UINT_LEAST64_MAX
    UINT_LEAST64_WIDTH UINT_LEAST8_MAX UINT_LEAST8_WIDTH UINT_MAX UINT_WIDTH ULLONG_MAX ULLONG_WIDTH
    ULONG_LONG_MAX ULONG_MAX ULONG_WIDTH USHRT_MAX USHRT_WIDTH WCHAR_MAX WCHAR_MIN WCHAR_WIDTH
    WCONTINUED WEXITED WEXITSTATUS WIFCONTINUED WIFEXITED WIFSIGNALED WIFSTOPPED WINT_MAX WINT_MIN
    WINT_WIDTH WNOHANG WNOWAIT WORD_BIT WSTOPPED WSTOPSIG WTERMSIG WUNTRACED XATTR_LIST_MAX
    XATTR_NAME_MAX XATTR_SIZE_MAX alloca be16toh be32toh be64toh errno fpclassify htobe16 htobe32
    htobe64 htole16 htole32 htole64 iscanonical iseqsig isfinite isgreater isgreaterequal isinf isless
    islessequal islessgreater isnan isnormal issignaling issubnormal isunordered iszero le16toh le32toh
    le64toh linux math_errhandling offsetof signbit stderr stdin stdout strdupa strndupa unix
    i386 i486 i586 i686 sparc sun mips vax hppa m68k mc68000 pyr sequent ns32000 u370 u3b u3b2 u3b5 u3b15
    u3b20d gould tahoe ibm032 ibm370 interdata nomacros mc68010 mc68020 bsd4_2 bsd4_3 unix linux
    """.split()
)
"""Macros of the headers generated C includes, errno names, and gcc's GNU-mode predefined macros."""

CASADI_MACROS = frozenset({"casadi_real", "casadi_int"})
"""The macros ``casadi.CodeGenerator(..., {"with_header": True})`` writes into ``<prefix>_casadi.h`` outside
the ``<prefix>_casadi_`` namespace (CasADi 3.6-3.8; ``tests/test_names.py`` re-reads what the installed CasADi
generates)."""

SYSTEM_HEADERS = frozenset(
    """
    assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp signal stdalign stdarg
    stdatomic stdbit stdbool stdckdint stddef stdint stdio stdlib stdnoreturn string tgmath threads time uchar
    wchar wctype aio cpio dirent dlfcn fcntl fmtmsg fnmatch ftw glob grp iconv langinfo libgen libintl monetary
    mqueue ndbm netdb nl_types poll pthread pwd regex sched search semaphore spawn strings stropts syslog tar
    termios trace ulimit unistd utime utmpx wordexp alloca argp byteswap elf endian err error execinfo features
    features-time64 getopt link malloc memory obstack paths printf stdc-predef sysexits values wait
    fmi2Functions fmi2FunctionTypes fmi2TypesPlatform fmi3Functions fmi3FunctionTypes fmi3PlatformTypes
    fmiFunctions fmiModelFunctions fmiModelTypes fmiPlatformTypes casadi
    """.split()
)
"""Header stems (``<stem>.h``) a generated header must not take: C, POSIX, glibc and FMI headers."""

_SHADOWED = frozenset(name.lower() for name in SYSTEM_HEADERS)
_RESERVED_COMPONENT = re.compile(r"_(rt|casadi)(_|$)")
_CLOSED_END = re.compile(r"_closed\Z")
"""``P_closed``: its loop type ``P_closed_loop`` is the closed-loop function of the prefix ``P``."""
_FILE_END = re.compile(r"_(loop|parts|part[0-9]+)\Z")
"""``P_loop``, ``P_parts``, ``P_part<k>``: the main files ``<prefix>.h``/``.c`` of such a prefix are the loop files of
the prefix ``P`` (the same names and include guard), its internal header of the parts' prototypes (``P_parts.h``, with
its guard) or one of its part files (one program, or one build folder, cannot hold both)."""
_FMI = re.compile(r"(fmi|FMI)[23]")
_CASADI_NAME_START = re.compile(r"[A-Za-z][A-Za-z0-9]*(_[A-Za-z0-9]+)*\Z")
"""A prefix ``P`` whose ``P_casadi_<quantity>`` passes ``casadi.Function.check_name`` (the names ``null``,
``jac`` and ``hess`` CasADi also refuses never end in ``_casadi_<quantity>``)."""


def parameter_name_problem(name: str) -> str | None:
    """Why a parameter cannot be a field of the generated parameter struct, or None."""
    if name.startswith("_"):
        return f"parameter {name!r} begins with an underscore, which C reserves to the compiler and its library"
    if name in RESERVED_MACROS:
        return f"parameter {name!r} is a macro of the C headers or of gcc ({name} would be replaced in the generated C); rename it"
    if _FMI.match(name):
        return f"parameter {name!r} is in the FMI namespace (fmi2*/fmi3*); rename it"
    if name in CASADI_MACROS:
        return f"parameter {name!r} is a macro of the generated CasADi header ({name} would be replaced in the generated C); rename it"
    return None


def prefix_problem(prefix: str, header_stems: tuple[str, ...]) -> str | None:
    """Why ``prefix`` cannot name generated C whose headers are ``<stem>.h`` for ``header_stems``, or None."""
    if prefix.startswith("_"):
        return (f"prefix {prefix!r} begins with an underscore, which C reserves to the compiler and its library; "
                f"choose another model name")
    if not _CASADI_NAME_START.match(prefix):
        return (f"prefix {prefix!r} has two underscores in a row or ends with one, which CasADi function names "
                f"({prefix}_casadi_rhs, ...) may not; choose another model name")
    if (match := _RESERVED_COMPONENT.search(prefix)) is not None:
        return (f"prefix {prefix!r} contains {match.group(0).rstrip('_')!r}, the namespace of the runtime or the CasADi C "
                f"of another prefix; choose another model name")
    if _CLOSED_END.search(prefix):
        stem = prefix[: -len("_closed")]
        return (f"prefix {prefix!r} ends in '_closed': its loop type {prefix}_loop would be the closed-loop function of "
                f"the prefix {stem!r}, so the two could not share a program; choose another model name")
    for stem in header_stems:
        if stem.lower() in _SHADOWED:
            return f"prefix {prefix!r} would write {stem}.h, which shadows a system or FMI header; choose another model name"
    return None


def companion_problem(prefix: str) -> str | None:
    """Why the files of ``prefix`` would be another prefix's companions (``X_loop`` writes ``X_loop.h``, the loop
    header of ``X``, with its include guard; ``X_parts`` writes ``X_parts.h``, the header of the part files of ``X``;
    ``X_part2`` writes ``X_part2.c``), or None.  Asked where the C is written for a user to build
    (``generate``): the tool's own builds compile each library alone."""
    if (match := _FILE_END.search(prefix)) is None:
        return None
    stem = prefix[: match.start()]
    clash = {"loop": f"its {prefix}.h and {prefix}.c are the names (and include guard) of the loop files of the prefix {stem!r}",
             "parts": f"its {prefix}.h is the name (and include guard) of the header of the part files of the prefix {stem!r}",
             }.get(match.group(1), f"its {prefix}.c is the name of a part file of the prefix {stem!r}")
    return (f"prefix {prefix!r} ends in {match.group(0)!r}: {clash}, so the two libraries could not share a program; "
            f"choose another model name")


def reserved_identifiers(prefix: str, sources: dict[str, str]) -> list[str]:
    """The generated ``<prefix>_...`` identifiers in ``sources`` that a header or gcc defines."""
    tokens = set()
    pattern = re.compile(rf"\b{re.escape(prefix)}_[A-Za-z0-9_]*")
    for text in sources.values():
        tokens.update(pattern.findall(text))
    return sorted(tokens & RESERVED_MACROS)
