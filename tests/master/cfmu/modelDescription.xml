<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="MasterTestC" guid="{4f1d2c3e-7a5b-4c6d-9e8f-0a1b2c3d4e5f}"
    description="C test model of the master tests" generationTool="hand-written" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="mastertest_c" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="km"><BaseUnit m="1" factor="1000"/></Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="Mode"><Enumeration><Item name="off" value="1"/><Item name="on" value="2"/></Enumeration></SimpleType>
    <SimpleType name="Level"><Enumeration><Item name="off" value="10"/><Item name="on" value="20"/></Enumeration></SimpleType>
  </TypeDefinitions>
  <ModelVariables>
    <ScalarVariable name="k" valueReference="0" causality="parameter" variability="tunable"><Real start="2"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="1" causality="input"><Real start="0" unit="km"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="2" causality="output"><Real unit="km"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="3" causality="output"><Real unit="km"/></ScalarVariable>
    <ScalarVariable name="max_step" valueReference="4" causality="parameter" variability="fixed"><Real start="1e300"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="5" causality="output" variability="discrete"><Integer/></ScalarVariable>
    <ScalarVariable name="mode" valueReference="6" causality="parameter" variability="fixed"><Enumeration declaredType="Mode" start="1"/></ScalarVariable>
    <ScalarVariable name="mode_out" valueReference="7" causality="output" variability="discrete"><Enumeration declaredType="Mode"/></ScalarVariable>
    <ScalarVariable name="level_in" valueReference="8" causality="input" variability="discrete"><Enumeration declaredType="Level" start="10"/></ScalarVariable>
    <ScalarVariable name="level_echo" valueReference="9" causality="output" variability="discrete"><Integer/></ScalarVariable>
    <ScalarVariable name="b_in" valueReference="10" causality="input" variability="discrete"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="b_out" valueReference="11" causality="output" variability="discrete"><Boolean/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies="2"/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="10" dependencies="9"/>
      <Unknown index="12" dependencies="11"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3" dependencies="1 2"/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="8" dependencies="7"/>
      <Unknown index="10" dependencies="9"/>
      <Unknown index="12" dependencies="11"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
