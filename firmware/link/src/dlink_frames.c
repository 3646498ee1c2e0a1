/* Frame encoders (node -> host) and the command parser (host -> node); see dlink_proto.h.
 *
 * Fields are packed by hand, little-endian, through unsigned arithmetic with explicit casts so
 * that nothing depends on the width of `int`, on struct padding or on the host's byte order.
 */
#include "dlink/dlink_proto.h"
#include "dlink/dlink_cobs.h"
#include "dlink/dlink_crc16.h"

#define DLINK_MAX_PAYLOAD DLINK_P_ORIENTATION_RAW

static uint8_t *put_u8(uint8_t *p, uint8_t v)
{
    *p = v;
    return p + 1;
}

static uint8_t *put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((uint16_t)(v >> 8) & 0xFFu);
    return p + 2;
}

static uint8_t *put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
    p[2] = (uint8_t)((v >> 16) & 0xFFu);
    p[3] = (uint8_t)((v >> 24) & 0xFFu);
    return p + 4;
}

/* Two's complement bit patterns: conversion of a negative value to an unsigned type is
 * defined (modulo 2^N) in C99. */
static uint8_t *put_i16(uint8_t *p, int16_t v)
{
    return put_u16(p, (uint16_t)v);
}

static uint8_t *put_i32(uint8_t *p, int32_t v)
{
    return put_u32(p, (uint32_t)v);
}

static uint16_t get_u16(const uint8_t *p)
{
    return (uint16_t)((uint16_t)p[0] | (uint16_t)((uint16_t)p[1] << 8));
}

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* Unsigned -> signed without implementation-defined conversion of out-of-range values. */
static int16_t as_i16(uint16_t u)
{
    if (u <= 0x7FFFu) {
        return (int16_t)u;
    }
    return (int16_t)(-(int16_t)(uint16_t)(0xFFFFu - u) - 1);
}

static int32_t as_i32(uint32_t u)
{
    if (u <= 0x7FFFFFFFUL) {
        return (int32_t)u;
    }
    return (int32_t)(-(int32_t)(uint32_t)(0xFFFFFFFFUL - u) - 1L);
}

size_t dlink_encode_frame(uint8_t type, uint16_t seq, const uint8_t *payload, size_t plen,
                          uint8_t *out, size_t cap)
{
    uint8_t frame[DLINK_OVERHEAD + DLINK_MAX_PAYLOAD];
    uint16_t crc;
    size_t i;
    size_t n;
    size_t flen = DLINK_OVERHEAD + plen;

    if (plen > DLINK_MAX_PAYLOAD || cap < 2u) {
        return 0u;
    }
    frame[0] = type;
    (void)put_u16(&frame[1], seq);
    for (i = 0u; i < plen; i++) {
        frame[DLINK_HEADER_SIZE + i] = payload[i];
    }
    crc = dlink_crc16(DLINK_CRC16_INIT, frame, DLINK_HEADER_SIZE + plen);
    frame[DLINK_HEADER_SIZE + plen] = (uint8_t)(crc >> 8);          /* CRC: MSB first */
    frame[DLINK_HEADER_SIZE + plen + 1u] = (uint8_t)(crc & 0xFFu);
    n = dlink_cobs_encode(frame, flen, out, cap - 1u);
    if (n == 0u) {
        return 0u;
    }
    out[n] = 0u;                                                      /* delimiter */
    return n + 1u;
}

static size_t finish(uint16_t *seq, uint8_t type, const uint8_t *payload, size_t plen,
                     uint8_t *out, size_t cap)
{
    size_t n = dlink_encode_frame(type, *seq, payload, plen, out, cap);
    if (n != 0u) {
        *seq = (uint16_t)(*seq + 1u);
    }
    return n;
}

/* The identity prefix HELLO and STATUS share (the same member names in both messages): protocol
 * version, firmware major.minor.patch, MCU. A macro, not a function: the node build inlines put_u8,
 * and a five-argument call would cost stack traffic (+36 B measured). */
#define PUT_IDENT(w, m)                                                                        \
    put_u8(put_u8(put_u8(put_u8(put_u8((w), (m)->protocol_version), (m)->fw_major), (m)->fw_minor), \
                  (m)->fw_patch),                                                              \
           (m)->mcu)

size_t dlink_encode_hello(uint16_t *seq, const dlink_hello_t *m, uint8_t *out, size_t cap)
{
    uint8_t p[DLINK_P_HELLO];
    uint8_t *w = p;
    w = PUT_IDENT(w, m);
    (void)put_u8(w, m->reset_cause);
    return finish(seq, DLINK_T_HELLO, p, sizeof p, out, cap);
}

size_t dlink_encode_status(uint16_t *seq, const dlink_status_t *m, uint8_t *out, size_t cap)
{
    uint8_t p[DLINK_P_STATUS];
    uint8_t *w = p;
    w = PUT_IDENT(w, m);
    w = put_u8(w, m->state);
    w = put_u16(w, m->rate_hz);
    w = put_u32(w, m->overruns);
    w = put_u16(w, m->rx_crc_errors);
    w = put_u16(w, m->rx_framing_errors);
    w = put_u16(w, m->rx_seq_gaps);
    w = put_u16(w, m->tx_dropped);
    w = put_u16(w, m->battery_mv);
    w = put_u32(w, m->uptime_s);
    (void)put_u32(w, m->samples);
    return finish(seq, DLINK_T_STATUS, p, sizeof p, out, cap);
}

size_t dlink_encode_orientation(uint16_t *seq, const dlink_orientation_t *m, uint8_t *out, size_t cap)
{
    return dlink_encode_orientation_as(seq, m, m->has_raw, out, cap);
}

size_t dlink_encode_orientation_as(uint16_t *seq, const dlink_orientation_t *m, bool with_raw,
                                   uint8_t *out, size_t cap)
{
    uint8_t p[DLINK_P_ORIENTATION_RAW];
    uint8_t *w = p;
    uint8_t i;
    w = put_u32(w, m->counter);
    for (i = 0u; i < 4u; i++) {
        w = put_i32(w, m->q_q30[i]);
    }
    w = put_u8(w, m->flags);
    w = put_u8(w, m->n);
    if (!with_raw) {
        return finish(seq, DLINK_T_ORIENTATION, p, DLINK_P_ORIENTATION, out, cap);
    }
    for (i = 0u; i < 9u; i++) {
        w = put_i16(w, m->raw[i]);
    }
    return finish(seq, DLINK_T_ORIENTATION_RAW, p, DLINK_P_ORIENTATION_RAW, out, cap);
}

size_t dlink_encode_ack(uint16_t *seq, uint8_t cmd_type, uint16_t cmd_seq, uint8_t *out, size_t cap)
{
    uint8_t p[DLINK_P_ACK];
    (void)put_u16(put_u8(p, cmd_type), cmd_seq);
    return finish(seq, DLINK_T_ACK, p, sizeof p, out, cap);
}

size_t dlink_encode_error(uint16_t *seq, uint8_t code, uint8_t cmd_type, uint16_t cmd_seq,
                          uint8_t detail, uint8_t *out, size_t cap)
{
    uint8_t p[DLINK_P_ERROR];
    uint8_t *w = p;
    w = put_u8(w, code);
    w = put_u8(w, cmd_type);
    w = put_u16(w, cmd_seq);
    (void)put_u8(w, detail);
    return finish(seq, DLINK_T_ERROR, p, sizeof p, out, cap);
}

size_t dlink_encode_setting(uint16_t *seq, uint8_t id, int32_t value, uint8_t *out, size_t cap)
{
    uint8_t p[DLINK_P_SETTING];
    (void)put_i32(put_u8(p, id), value);
    return finish(seq, DLINK_T_SETTING, p, sizeof p, out, cap);
}

int dlink_command_payload_size(uint8_t type)
{
    switch (type) {
    case DLINK_C_HELLO:       return (int)DLINK_P_C_HELLO;
    case DLINK_C_GET_STATUS:  return (int)DLINK_P_C_GET_STATUS;
    case DLINK_C_START:       return (int)DLINK_P_C_START;
    case DLINK_C_STOP:        return (int)DLINK_P_C_STOP;
    case DLINK_C_SET_RATE:    return (int)DLINK_P_C_SET_RATE;
    case DLINK_C_SET_SETTING: return (int)DLINK_P_C_SET_SETTING;
    case DLINK_C_GET_SETTING: return (int)DLINK_P_C_GET_SETTING;
    case DLINK_C_CALIBRATE:   return (int)DLINK_P_C_CALIBRATE;
    case DLINK_C_REPLAY:      return (int)DLINK_P_C_REPLAY;
    default:                  return -1;
    }
}

uint8_t dlink_parse_command(const uint8_t *frame, size_t len, dlink_cmd_t *cmd)
{
    const uint8_t *p = frame + DLINK_HEADER_SIZE;
    int size;
    uint8_t i;

    if (len < DLINK_OVERHEAD) {
        return DLINK_E_BAD_FRAME;
    }
    if (dlink_crc16(DLINK_CRC16_INIT, frame, len) != 0u) {
        return DLINK_E_BAD_CRC;
    }
    cmd->type = frame[0];
    cmd->seq = get_u16(&frame[1]);
    size = dlink_command_payload_size(cmd->type);
    if (size < 0) {
        return DLINK_E_UNKNOWN_COMMAND;
    }
    if (len != DLINK_OVERHEAD + (size_t)size) {
        return DLINK_E_BAD_LENGTH;
    }
    switch (cmd->type) {
    case DLINK_C_START:
        cmd->u.start.source = p[0];
        cmd->u.start.output = p[1];
        break;
    case DLINK_C_SET_RATE:
        cmd->u.rate_hz = get_u16(p);
        break;
    case DLINK_C_SET_SETTING:
        cmd->u.setting.id = p[0];
        cmd->u.setting.value = as_i32(get_u32(p + 1));
        break;
    case DLINK_C_GET_SETTING:
        cmd->u.setting.id = p[0];
        cmd->u.setting.value = 0;
        break;
    case DLINK_C_CALIBRATE:
        cmd->u.duration_ms = get_u16(p);
        break;
    case DLINK_C_REPLAY:
        for (i = 0u; i < 9u; i++) {
            cmd->u.replay.raw[i] = as_i16(get_u16(p + 2u * i));
        }
        cmd->u.replay.dt_us = get_u32(p + 18);
        break;
    default:   /* HELLO, GET_STATUS, STOP: no payload */
        break;
    }
    return 0u;
}
