#version 300 es
// The head every pass shares: full precision, integer texel fetches.
precision highp float;
precision highp int;
precision highp sampler2D;
