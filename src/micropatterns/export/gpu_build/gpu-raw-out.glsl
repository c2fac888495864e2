// The raw moments' two targets: channels 0-3 and channel 4 (k = 2's cross moment; R32F).
layout(location = 0) out vec4 a;
layout(location = 1) out vec4 b;
