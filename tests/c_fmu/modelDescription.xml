<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="CircleC" guid="{7c3e1b2a-0c1d-4e5f-9a8b-1234567890ab}"
  description="A target on the circle of eq. (21), hand-written in C (test FMU)"
  generationTool="auvtrack tests" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="CircleC" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="deg"><BaseUnit rad="1" factor="0.017453292519943295"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1440" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/></ScalarVariable>
    <ScalarVariable name="heading" valueReference="2" causality="output" variability="continuous" initial="calculated">
      <Real unit="deg"/></ScalarVariable>
    <ScalarVariable name="cx" valueReference="3" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="300"/></ScalarVariable>
    <ScalarVariable name="cy" valueReference="4" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="200"/></ScalarVariable>
    <ScalarVariable name="R" valueReference="5" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="100"/></ScalarVariable>
    <ScalarVariable name="w" valueReference="6" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" start="0.004363323129985824"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1" dependencies="4 6 7"/>
      <Unknown index="2" dependencies="5 6 7"/>
      <Unknown index="3" dependencies="6 7"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
