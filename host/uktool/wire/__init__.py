"""The wire protocol as the host speaks it: COBS framing, CRCs, message codec, link layer.

    generated.py the message, enum and parameter tables generated from protocol/uktool-protocol.yaml
    cobs.py, crc.py, codec.py  framing and payload encoding (pure)
    link.py      the link layer: sequence numbers, retransmission, pipelining over a stream
    params.py    device parameters in real units: names, ranges, raw <-> real conversion (pure)
    errors.py    the codec's errors

May import: uktool.errors only.
"""
