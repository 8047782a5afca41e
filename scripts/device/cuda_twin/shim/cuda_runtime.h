#pragma once
#include <cstdint>
#include <cstring>
#include <algorithm>
#include <cstdlib>
#define __device__
#define __global__
#define __forceinline__ inline
#define __launch_bounds__(...)
struct uint4 { unsigned x, y, z, w; };
struct float3 { float x, y, z; };
struct float2 { float x, y; };
struct float4 { float x, y, z, w; };
inline float4 make_float4(float a, float b, float c, float d) { return {a, b, c, d}; }
inline float2 make_float2(float a, float b) { return {a, b}; }
struct dim3i { unsigned x; };
static dim3i blockIdx, threadIdx;
inline uint4 make_uint4(unsigned a, unsigned b, unsigned c, unsigned d) { return {a, b, c, d}; }
inline float3 make_float3(float a, float b, float c) { return {a, b, c}; }
inline float __uint_as_float(unsigned u) { float f; memcpy(&f, &u, 4); return f; }
inline unsigned __float_as_uint(float f) { unsigned u; memcpy(&u, &f, 4); return u; }
#include <cmath>
inline float rsqrtf(float x){return 1.0f/std::sqrt(x);}
inline float atomicAdd(float* p, float v) { float o = *p; *p += v; return o; }
inline unsigned min(unsigned a, unsigned b) { return a < b ? a : b; }
inline unsigned max(unsigned a, unsigned b) { return a > b ? a : b; }
inline int max(int a, int b) { return a > b ? a : b; }
typedef int cudaError_t; const int cudaSuccess = 0;
inline const char* cudaGetErrorString(int) { return ""; }
template <class T> inline int cudaMalloc(T** p, size_t n) { *p=(T*)calloc(n,1); return 0; }
inline int cudaMemcpy(void*d, const void*s, size_t n, int) { memcpy(d,s,n); return 0; }
const int cudaMemcpyHostToDevice = 0, cudaMemcpyDeviceToHost = 1;
inline int cudaMemset(void*p, int v, size_t n) { memset(p,v,n); return 0; }
struct cudaFuncAttributes { int numRegs; size_t localSizeBytes; };
template <class F> inline int cudaFuncGetAttributes(cudaFuncAttributes*, F) { return 0; }
typedef int cudaEvent_t;
inline int cudaEventCreate(cudaEvent_t*) { return 0; }
inline int cudaEventRecord(cudaEvent_t) { return 0; }
inline int cudaEventSynchronize(cudaEvent_t) { return 0; }
inline int cudaEventElapsedTime(float*, cudaEvent_t, cudaEvent_t) { return 0; }
inline int cudaGetLastError() { return 0; }
#define __shared__ static
