//! Orthonormal Haar wavelets on cube-map faces (owned by the wavelets issue).
