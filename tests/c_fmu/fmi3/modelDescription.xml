<?xml version="1.0" encoding="UTF-8"?>
<!-- Types3 (types3.c): FMI 3.0 co-simulation; x' = k * enable + u, x(startTime) = x0. -->
<fmiModelDescription fmiVersion="3.0" modelName="Types3"
  instantiationToken="{9a1d3c5e-7b2f-4e60-8c4d-2f3e4a5b6c03}"
  description="FMI 3.0 types: Float64, Float32, Int32, UInt64, Boolean, a Float64 array; hand-written in C (test FMU)"
  generationTool="auvtrack tests" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="Types3" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="true" canSerializeFMUState="true" hasEventMode="false"
    canReturnEarlyAfterIntermediateUpdate="false" providesIntermediateUpdate="false"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"/>
    <Float64 name="x0" valueReference="1" causality="parameter" variability="fixed" start="1" unit="m"
      description="x at the start time"/>
    <Float64 name="k" valueReference="2" causality="parameter" variability="fixed" start="2" unit="m/s"
      description="speed while enable is true"/>
    <Float64 name="u" valueReference="3" causality="input" variability="continuous" start="0" unit="m/s"
      description="speed added, held over each step"/>
    <Float64 name="x" valueReference="4" causality="output" variability="continuous" unit="m"
      description="x0 + integral of k * enable + u"/>
    <Boolean name="enable" valueReference="5" causality="input" variability="discrete" start="true"
      description="k acts while true"/>
    <Int32 name="increment" valueReference="6" causality="input" variability="discrete" start="1"
      description="added to count at each step"/>
    <Int32 name="count" valueReference="7" causality="output" variability="discrete"
      description="sum of the increments of the steps taken"/>
    <Float64 name="v" valueReference="8" causality="output" variability="continuous" unit="m"
      description="(x, 2 x, 3 x)">
      <Dimension start="3"/>
    </Float64>
    <Float32 name="gain" valueReference="9" causality="input" variability="continuous" start="0.5"
      description="factor of y"/>
    <Float32 name="y" valueReference="10" causality="output" variability="continuous" unit="m"
      description="gain * x in single precision"/>
    <UInt64 name="tick" valueReference="11" causality="parameter" variability="fixed" start="4294967297"
      description="ticks per count (2^32 + 1)"/>
    <UInt64 name="ticks" valueReference="12" causality="output" variability="discrete"
      description="count * tick"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="4" dependencies=""/>
    <Output valueReference="7" dependencies=""/>
    <Output valueReference="8" dependencies=""/>
    <Output valueReference="10" dependencies="9"/>
    <Output valueReference="12" dependencies=""/>
    <InitialUnknown valueReference="4" dependencies="1"/>
    <InitialUnknown valueReference="7" dependencies=""/>
    <InitialUnknown valueReference="8" dependencies="1"/>
    <InitialUnknown valueReference="10" dependencies="1 9"/>
    <InitialUnknown valueReference="12" dependencies="11"/>
  </ModelStructure>
</fmiModelDescription>
