//! Four vehicles' flags, `bool`s of a byte each, read or written as one
//! little-endian word, and four lanes' masks of a bit each (bit `k` lane
//! `k`), turned into each other by one multiplication whose partial
//! products never overlap (the four-lane measures and updates).

/// Bits 0..4 of `bits` as the bytes 0 or 1 of a word (valid `bool`s).
#[cfg_attr(not(lanes4), allow(dead_code))]
#[inline(always)]
pub(super) fn to_bytes(bits: u32) -> u32 {
    // bit k lands at k, k + 7, k + 14 and k + 21; byte k's low bit is 8 k
    bits.wrapping_mul(0x0020_4081) & 0x0101_0101
}

/// A word of four bytes of 0 or 1 as bits 0..4.
#[cfg_attr(not(lanes4), allow(dead_code))]
#[inline(always)]
pub(super) fn to_bits(bytes: u32) -> u32 {
    // byte k's bit 8 k lands at 25 + k among others below bit 25 or above 28
    bytes.wrapping_mul(0x0204_0810) >> 25 & 0xF
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_and_bytes_are_each_others() {
        for bits in 0..16u32 {
            let flags: [u8; 4] = std::array::from_fn(|k| (bits >> k & 1) as u8);
            assert_eq!(to_bytes(bits), u32::from_le_bytes(flags), "{bits:04b}");
            assert_eq!(to_bits(u32::from_le_bytes(flags)), bits, "{bits:04b}");
        }
    }
}
