"""The wire protocol: definition, framing (COBS + CRC-16), messages and the link layer."""
