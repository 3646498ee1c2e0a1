/*
 * timing_seq.S -- one instruction of every timing class of the classic MSP430 CPU, for
 * tests/test_msp430_iss.py: the cycles from dq_timing_begin to dq_timing_end, counted by
 * hand from the MSP430x1xx Family User's Guide (SLAU049, "Format I/II instruction
 * cycles"), are in the right column; the total is 90. Constant-generator operands
 * (#0 #1 #2 #4 #8 #-1) take register-mode time. mspdebug 0.22 charges 101 (see
 * host/dipahrs/msp430iss.py).
 */
        .text
        .global dq_timing_seq
        .type   dq_timing_seq,@function
dq_timing_seq:
        push    r10
        mov     #dq_timing_buf, r10
        .global dq_timing_begin
        .type   dq_timing_begin,@function
dq_timing_begin:
        mov     r12, r13                 /* Rn -> Rm              1 */
        add     #0x1234, r13             /* #N -> Rm              2 */
        mov     @r10, r14                /* @Rn -> Rm             2 */
        mov     @r10+, r15               /* @Rn+ -> Rm            2 */
        mov     2(r10), r14              /* x(Rn) -> Rm           3 */
        mov     &dq_timing_buf, r14      /* &EDE -> Rm            3 */
        mov     r13, 0(r10)              /* Rn -> x(Rm)           4 */
        mov     #0x55, 2(r10)            /* #N -> x(Rm)           5 */
        mov     @r10, 4(r10)             /* @Rn -> x(Rm)          5 */
        mov     2(r10), &dq_timing_buf   /* x(Rn) -> &EDE         6 */
        add     #1, r13                  /* CG #1 -> Rm           1 */
        add     #2, r13                  /* CG #2 -> Rm           1 */
        add     #4, r13                  /* CG #4 -> Rm           1 */
        add     #8, r13                  /* CG #8 -> Rm           1 */
        add     #-1, r13                 /* CG #-1 -> Rm          1 */
        mov     #0, r13                  /* CG #0 -> Rm           1 */
        mov     #1, 0(r10)               /* CG #1 -> x(Rm)        4 */
        rra     r13                      /* Format II, Rn         1 */
        rra     @r10                     /* Format II, @Rn        3 */
        swpb    0(r10)                   /* Format II, x(Rn)      4 */
        sxt     r13                      /* Format II, Rn         1 */
        push    r13                      /* PUSH Rn               3 */
        push    #8                       /* PUSH CG #8            3 */
        .word   0x122a                  /* push @r10 (the assembler lacks the form): PUSH @Rn              4 */
        .word   0x121a, 2               /* push 2(r10): PUSH x(Rn)            5 */
        add     #8, r1                   /* CG #8 -> Rm (SP)      1 */
        jmp     1f                       /* jump                  2 */
1:      cmp     r13, r13                 /* Rn -> Rm              1 */
        jne     1b                       /* jump (not taken)      2 */
        call    #dq_timing_leaf          /* CALL #N               5  + RET 3 */
        mov     #dq_timing_leaf, r11     /* #N -> Rm              2 */
        call    r11                      /* CALL Rn               4  + RET 3 */
        .global dq_timing_end
        .type   dq_timing_end,@function
dq_timing_end:
        pop     r10
        ret

        .type   dq_timing_leaf,@function
dq_timing_leaf:
        ret                              /* MOV @SP+, PC          3 */

        .bss
        .balign 2
dq_timing_buf:
        .skip   16
